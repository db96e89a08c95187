"""
Segmenting the grating demonstrations
=====================================

The 12 KUKA carrot-grating demonstrations segmented jointly by the deep segmenter (autoencoder with
the eq. 1 manifold term, RNN, eq. 2 spectral clustering, one boundary criterion), without labels,
scored against the recorded phase labels.

Run: ``SEGPROMP_DATA=../shared/data .venv/bin/python examples/grating_segmentation.py`` (needs
``segpromp[deep,plot]``); writes ``results/examples/grating_segmentation.png``.
"""

import numpy as np

import segpromp as sp
from segpromp.datasets.real import load_grating

data = load_grating()
segmenter = sp.DeepSegmenter(random_state=0).fit(data.demos)  # one state means the same phase in every demo
scores = [sp.metrics.covering(truth, found, len(demo))
          for demo, truth, found in zip(data.demos, data.change_points, segmenter.change_points_)]
print(f"covering per demo: {np.round(scores, 3).tolist()}; mean {np.mean(scores):.3f}")
print(f"states found: {segmenter.n_states_} (the recording's phases: reach, grate, retreat)")

fig = sp.plotting.plot_segmentation(data.demos[0][:, :3], segmenter.change_points_[0], labels=segmenter.labels_[0],
                                    true_change_points=data.change_points[0])
print("wrote", sp.plotting.save_figure(fig, "results/examples/grating_segmentation.png"))
