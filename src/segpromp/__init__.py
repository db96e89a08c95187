"""segpromp: unsupervised trajectory segmentation and conditional ProMPs.

Turns continuous, unlabeled robot motion recordings into reusable movement
primitives that can be conditioned, adapted and executed.

``import segpromp`` stays light: it imports neither torch nor matplotlib, and the
public names below are loaded on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

# public name -> module that defines it
_EXPORTS = {
    "paper_basis": "segpromp.basis",
    "GaussianBasis": "segpromp.basis",
    "VonMisesBasis": "segpromp.basis",
    "phase_grid": "segpromp.basis",
    "ProMP": "segpromp.promp",
    "RhythmicProMP": "segpromp.rhythmic",
    "ContextualProMP": "segpromp.context",
    "OnlineAdapter": "segpromp.adapt",
    "avoid_obstacles": "segpromp.adapt",
    "PeakKMeansSegmenter": "segpromp.segmentation",
    "SpectralSegmenter": "segpromp.segmentation",
    "DeepSegmenter": "segpromp.segmentation",
    "PrimitiveLibrary": "segpromp.library",
    "Skill": "segpromp.skill",
    "SkillRollout": "segpromp.skill",
    "SegprompError": "segpromp.exceptions",
    "ValidationError": "segpromp.exceptions",
    "NotFittedError": "segpromp.exceptions",
    "ModelFileError": "segpromp.exceptions",
    "DataFileError": "segpromp.exceptions",
    "InfeasibleError": "segpromp.exceptions",
}
_SUBMODULES = {"datasets", "metrics", "io", "plotting", "segmentation", "exceptions", "robot"}

__all__ = sorted([*_EXPORTS, *_SUBMODULES, "__version__"])


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
    elif name == "metrics":
        value = importlib.import_module("segpromp.segmentation.metrics")
    elif name in _SUBMODULES:
        value = importlib.import_module(f"segpromp.{name}")
    else:
        raise AttributeError(f"module 'segpromp' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
