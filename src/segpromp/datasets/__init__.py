"""Datasets: the paper's synthetic generator, ``synthetic_task`` and ``grating_task`` (with ground truth) and loaders for real recordings."""

from __future__ import annotations

import importlib
from typing import Any

from .synthetic import STATE_KINDS, DemoSet, GroundTruth, TaskTruth, grating_task, paper_trajectory, synthetic_task

_REAL = {"data_dir", "load_grating", "load_tssb", "load_basicmotions", "load_epfl3d", "load_gaitmap", "load_lasa", "lasa_shapes"}

__all__ = ["DemoSet", "GroundTruth", "TaskTruth", "STATE_KINDS", "grating_task", "paper_trajectory", "synthetic_task", *sorted(_REAL)]


def __getattr__(name: str) -> Any:
    if name in _REAL:
        return getattr(importlib.import_module("segpromp.datasets.real"), name)
    raise AttributeError(f"module 'segpromp.datasets' has no attribute {name!r}")
