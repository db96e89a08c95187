"""Unsupervised segmentation of recordings into recurring states.

* :class:`PeakKMeansSegmenter` — the paper's Algorithm 3 (peaks + k-means);
* :class:`SpectralSegmenter` — the paper's eq. (2) on sliding-window features;
* :class:`DeepSegmenter` — autoencoder + RNN + spectral clustering (needs ``segpromp[deep]``);
* :mod:`~segpromp.segmentation.features` — window descriptors shared by the segmenters, and
  the dominant period that sets the deep segmenter's window;
* :mod:`~segpromp.segmentation.boundaries` — the one criterion that turns states into change
  points: the window states cut into the phases of minimum description length;
* :mod:`~segpromp.segmentation.metrics` — covering, F1 and adjusted Rand scores.

``DeepSegmenter`` is loaded on first use, so ``import segpromp.segmentation`` works
without torch.
"""

from __future__ import annotations

import importlib
from typing import Any

from . import boundaries, features, metrics
from .base import BaseSegmenter
from .peaks import PeakKMeansSegmenter
from .spectral import SpectralSegmenter

__all__ = ["BaseSegmenter", "PeakKMeansSegmenter", "SpectralSegmenter", "DeepSegmenter", "boundaries", "features", "metrics"]


def __getattr__(name: str) -> Any:
    if name == "DeepSegmenter":
        return importlib.import_module(".deep", __name__).DeepSegmenter
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
