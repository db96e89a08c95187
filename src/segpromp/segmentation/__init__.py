"""Unsupervised segmentation of recordings into recurring states.

* :class:`PeakKMeansSegmenter` — the paper's Algorithm 3 (peaks + k-means);
* :class:`SpectralSegmenter` — the paper's eq. (2) on sliding-window features;
* :class:`DeepSegmenter` — autoencoder + RNN + spectral clustering (needs ``segpromp[deep]``);
* :mod:`~segpromp.segmentation.cuts` — change points where the nearest-neighbour graph of
  a recording's windows is cut significantly (an edge-count scan, top-down);
* :mod:`~segpromp.segmentation.jumps` — jumps of a piecewise-smooth noisy signal (a local
  likelihood-ratio scan) and a check that the signal follows that model;
* :mod:`~segpromp.segmentation.metrics` — covering, F1 and adjusted Rand scores.

``DeepSegmenter`` is loaded on first use, so ``import segpromp.segmentation`` works
without torch (and without ``deep.py``).
"""

from __future__ import annotations

import importlib
from typing import Any

from . import cuts, jumps, metrics
from .base import BaseSegmenter
from .peaks import PeakKMeansSegmenter
from .spectral import SpectralSegmenter

__all__ = ["BaseSegmenter", "PeakKMeansSegmenter", "SpectralSegmenter", "DeepSegmenter", "cuts", "jumps", "metrics"]


def __getattr__(name: str) -> Any:
    if name == "DeepSegmenter":
        return importlib.import_module(".deep", __name__).DeepSegmenter
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
