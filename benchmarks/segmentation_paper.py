"""Segmentation of the paper's trajectories: SpectralSegmenter vs the paper's baseline and peers.

Runs SpectralSegmenter, PeakKMeansSegmenter (the paper's Algorithm 3) and, when they are
installed, ClaSP (claspy ``BinaryClaSPSegmentation`` with its defaults) and ruptures
(``KernelCPD(kernel="rbf")``, ``pen=10``, on z-normalised channels) on
``paper_trajectory(random_state=seed)`` for seeds 0..19 (0..4 with ``--quick``), and prints
JSON: mean covering, mean F1 (margin 0.01) and mean seconds per recording for each method,
plus the ratio of SpectralSegmenter's covering to each peer's.

    python benchmarks/segmentation_paper.py [--quick] [--quiet] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

import segpromp as sp
from _common import emit
from segpromp.segmentation import PeakKMeansSegmenter, SpectralSegmenter, metrics


def _clasp(y: np.ndarray) -> np.ndarray:
    from claspy.segmentation import BinaryClaSPSegmentation

    return np.asarray(BinaryClaSPSegmentation().fit_predict(y), dtype=int)


def _ruptures(y: np.ndarray) -> np.ndarray:
    import ruptures

    x = (y - y.mean()) / y.std()
    bkps = ruptures.KernelCPD(kernel="rbf").fit(x.reshape(-1, 1)).predict(pen=10)
    return np.asarray([b for b in bkps if 0 < b < y.size], dtype=int)


def _methods() -> dict[str, Callable[[np.ndarray, int], np.ndarray]]:
    methods: dict[str, Callable[[np.ndarray, int], np.ndarray]] = {
        "SpectralSegmenter": lambda y, s: SpectralSegmenter(random_state=s).fit(y).change_points_,
        "PeakKMeansSegmenter (paper)": lambda y, s: PeakKMeansSegmenter(random_state=s).fit(y).change_points_,
    }
    try:
        import claspy.segmentation  # noqa: F401

        methods["ClaSP"] = lambda y, s: _clasp(y)
    except ImportError:
        pass
    try:
        import ruptures  # noqa: F401

        methods["ruptures KernelCPD rbf"] = lambda y, s: _ruptures(y)
    except ImportError:
        pass
    return methods


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="seeds 0..4 instead of 0..19")
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")
    parser.add_argument("--out", type=Path, help="also write the JSON here")
    args = parser.parse_args(argv)
    seeds = range(5 if args.quick else 20)
    methods = _methods()
    scores = {name: {"covering": [], "f1": [], "seconds": []} for name in methods}
    for i, seed in enumerate(seeds):
        _, y, truth = sp.datasets.paper_trajectory(random_state=seed)
        for name, method in methods.items():
            start = time.perf_counter()
            cps = method(y, seed)
            scores[name]["seconds"].append(time.perf_counter() - start)
            scores[name]["covering"].append(metrics.covering(truth.change_points, cps, y.size))
            scores[name]["f1"].append(metrics.f1_score(truth.change_points, cps, y.size))
        if not args.quiet:
            print(f"\rseed {i + 1}/{len(seeds)}", end="", file=sys.stderr, flush=True)
    if not args.quiet:
        print(file=sys.stderr)
    summary = {
        name: {key: float(np.mean(values)) for key, values in entry.items()} for name, entry in scores.items()
    }
    ours = summary["SpectralSegmenter"]["covering"]
    result = {
        "suite": "paper_trajectory",
        "seeds": list(seeds),
        "methods": summary,
        "covering_ratio_spectral_to": {
            name: ours / entry["covering"] for name, entry in summary.items() if name != "SpectralSegmenter"
        },
        "target_covering_spectral": 0.80,
    }
    return emit(result, args.out)


if __name__ == "__main__":
    main()
