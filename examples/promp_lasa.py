"""
A ProMP from LASA demonstrations
================================

Learn a ProMP from real handwriting demonstrations (LASA), condition it and plot it.

Run: ``.venv/bin/python examples/promp_lasa.py`` (needs ``segpromp[data,plot]``); writes
``results/examples/promp_lasa.png``.
"""

import numpy as np

import segpromp as sp

demos, times = sp.datasets.load_lasa("Sshape")
model = sp.ProMP(n_basis=20).fit(demos, t=times)
print(f"{len(demos)} demonstrations, {model.n_dims_} dimensions, weight covariance {model.weight_cov_.shape}")

# a new start point and a via-point; the rest of the movement follows the learned correlations
via_z = np.array([0.0, 0.6])
via_y = model.mean(via_z) + np.array([[3.0, -3.0], [-4.0, 2.0]])
conditioned = model.condition(via_z, via_y, var=0.01)
print("conditioned mean at the via-points:\n", conditioned.mean(via_z))
print("log-likelihood of the demonstrations:", model.log_likelihood(demos, t=times).round(1))

fig = sp.plotting.plot_conditioning(model, conditioned, demos, [np.linspace(0, 1, len(d)) for d in demos], via_z, via_y)
print("wrote", sp.plotting.save_figure(fig, "results/examples/promp_lasa.png"))
