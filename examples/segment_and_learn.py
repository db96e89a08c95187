"""
Segmentation and a primitive library
====================================

Segment an unlabeled recording, learn one ProMP per recurring state, rebuild the recording.

Run: ``.venv/bin/python examples/segment_and_learn.py``.
"""

import numpy as np

import segpromp as sp

t, y, truth = sp.datasets.paper_trajectory(random_state=0)
library = sp.PrimitiveLibrary(random_state=0).fit(y)
rebuilt = library.reconstruct()

print("true change points:    ", truth.change_points.tolist())
print("detected change points:", library.change_points_.tolist())
print("covering:", round(sp.metrics.covering(truth.change_points, library.change_points_, len(y)), 3))
print("states and their bases:", library.n_basis_)
print("MSE vs clean:", round(float(np.mean((rebuilt - truth.clean) ** 2)), 5))
