"""Reconstruction of the paper's trajectories: the paper's single ProMP vs segpromp's primitive library.

For ``paper_trajectory(random_state=seed)``, seeds 0..19, prints the median MSE against the
clean and the noisy trajectory of

* the paper's baseline: one ProMP with 10 Algorithm-1 bases over the whole trajectory (pinv);
* segpromp: ``PrimitiveLibrary()`` with its defaults (spectral segmentation, BIC, refinement);
* the same library on the true change points (an upper bound on what segmentation can give).

Targets (issue 3): library MSE vs clean ≤ 0.005 while MSE vs noisy ≥ 0.005 (not fitting the noise).

Usage: ``python benchmarks/library.py [--quick] [--out FILE.json]``
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

import segpromp as sp
from _common import emit
from segpromp.segmentation.base import BaseSegmenter, change_points_to_labels


class TrueChangePoints(BaseSegmenter):
    """Segments at the generator's true change points, every segment its own state (the oracle)."""

    def __init__(self, change_points: Any = None) -> None:
        self.change_points = change_points

    def _fit_labels(self, recordings: list[np.ndarray]) -> list[np.ndarray]:
        return [change_points_to_labels(self.change_points, r.shape[0]) for r in recordings]


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="5 seeds instead of 20")
    parser.add_argument("--out", type=Path, help="also write the JSON here")
    args = parser.parse_args(argv)
    seeds = range(5 if args.quick else 20)
    rows: dict[str, list[tuple[float, float, float]]] = {"paper baseline": [], "segpromp library": [], "library on true change points": []}
    for seed in seeds:
        print(f"[library bench] seed {seed + 1}/{len(seeds)}", file=sys.stderr, flush=True)
        t, y, truth = sp.datasets.paper_trajectory(random_state=seed)
        start = time.perf_counter()
        phi = sp.paper_basis(t, 10)
        baseline = phi @ (np.linalg.pinv(phi) @ y)
        fits = {"paper baseline": (baseline, time.perf_counter() - start)}
        start = time.perf_counter()
        rebuilt = sp.PrimitiveLibrary(random_state=seed).fit(y).reconstruct()
        fits["segpromp library"] = (rebuilt, time.perf_counter() - start)
        start = time.perf_counter()
        oracle = sp.PrimitiveLibrary(segmenter=TrueChangePoints(truth.change_points), refine=False).fit(y).reconstruct()
        fits["library on true change points"] = (oracle, time.perf_counter() - start)
        for name, (rec, seconds) in fits.items():
            rows[name].append((float(np.mean((rec - truth.clean) ** 2)), float(np.mean((rec - y) ** 2)), seconds))
    result = {
        "benchmark": "library",
        "data": f"paper_trajectory seeds 0..{len(seeds) - 1}",
        "methods": {
            name: {
                "median_mse_vs_clean": float(np.median([r[0] for r in values])),
                "median_mse_vs_noisy": float(np.median([r[1] for r in values])),
                "median_seconds": float(np.median([r[2] for r in values])),
            }
            for name, values in rows.items()
        },
        "targets": {"segpromp library": {"median_mse_vs_clean_at_most": 0.005, "median_mse_vs_noisy_at_least": 0.005}},
    }
    ours, base = result["methods"]["segpromp library"], result["methods"]["paper baseline"]
    result["ratio_baseline_over_library_mse_vs_clean"] = base["median_mse_vs_clean"] / ours["median_mse_vs_clean"]
    return emit(result, args.out)


if __name__ == "__main__":
    main()
