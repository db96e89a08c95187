"""
Online adaptation
=================

Adapt a ProMP while the movement runs: fold in each observed step, predict the rest, avoid an obstacle.

Run: ``.venv/bin/python examples/adapt_online.py``; writes ``results/examples/adapt_online.png``
and ``results/examples/avoidance.png``.
"""

import numpy as np

import segpromp as sp
from segpromp.adapt_demo import disturbed_paper_family, disturbed_paper_trajectory

# a ProMP from executions in which an obstacle scales the rest of the motion from a random onset
_, demos, _ = disturbed_paper_family(n_demos=40, random_state=0)  # (40, 1000)
model = sp.ProMP(n_basis=20).fit(demos[:, :, None])

# a new execution, disturbed at 40% of the way: observe it step by step
t, executed, clean = disturbed_paper_trajectory(onset=0.4, factor=0.5, random_state=1)
z = np.linspace(0.0, 1.0, len(executed))
adapter = sp.OnlineAdapter(model)
for phase, value in zip(z[:600], executed[:600]):
    adapter.update(phase, [value])
rest = z[600:]
before = np.sqrt(np.mean((model.mean(rest)[:, 0] - clean[600:]) ** 2))
after = np.sqrt(np.mean((adapter.mean(rest)[:, 0] - clean[600:]) ** 2))
print(f"RMSE of the predicted remainder: {before:.4f} unadapted, {after:.4f} after 600 updates")

prior = (model.mean(z)[:, 0], np.sqrt(model.var(z, noise=True)[:, 0]))
posterior = (adapter.mean(z)[:, 0], np.sqrt(adapter.var(z, noise=True)[:, 0]))
fig = sp.plotting.plot_adaptation(z, executed, 600, prior, posterior, truth=clean)
print("wrote", sp.plotting.save_figure(fig, "results/examples/adapt_online.png"))

# obstacle avoidance for a 2-D primitive: the smallest change of the weights that clears the obstacle
demos2d, times = sp.datasets.load_lasa("Angle")
model2d = sp.ProMP(n_basis=20).fit(demos2d, t=times)
center = model2d.mean(np.array([0.5]))[0]
adapted = sp.avoid_obstacles(model2d, centers=[center], radii=[3.0])
print("closest approach after avoidance:", np.linalg.norm(adapted.mean(sp.phase_grid(200)) - center, axis=1).min().round(3), "(radius 3.0)")
fig = sp.plotting.plot_avoidance(model2d, adapted, [center], [3.0])
print("wrote", sp.plotting.save_figure(fig, "results/examples/avoidance.png"))
