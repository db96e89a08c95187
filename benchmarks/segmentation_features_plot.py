"""Issue 14 diagnostic: DeepSegmenter's stage-4 features over time, with the truth and a K-state path.

For each named recording of the suites of ``segmentation.py``, the first principal components of
the features that the boundary stage reads (the fit of ``segmentation_boundaries.py``, from its
cache when given) are drawn against time, with the true change points (dashed) and the change
points of the library's boundary stage over the eq. (2) clustering into ``K`` states (red). It
shows what a number of states cuts: a drift through one phase, or a change the annotation does
not mark, and how much the features follow a periodic motion's phase.

Usage: ``python benchmarks/segmentation_features_plot.py [--cache DIR] [--states K] [--recordings SUITE:NAME ...] --out FILE.png``
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import segmentation_boundaries as boundaries_bench
from segmentation import load_suite

DEFAULT_RECORDINGS = ("grating:demo3", "basicmotions:recording_01.csv", "synthetic:T100000_seed1")


def main(argv: list[str] | None = None) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from sklearn.decomposition import PCA

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cache", type=Path, default=None, help="the fits' folder of segmentation_boundaries.py")
    parser.add_argument("--states", type=int, default=4, help="number of states of the path drawn")
    parser.add_argument("--recordings", nargs="+", default=list(DEFAULT_RECORDINGS), help="SUITE:NAME, as in segmentation.py")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    wanted = [tuple(r.split(":", 1)) for r in args.recordings]
    suites = {suite: {name: (x, truth) for name, x, truth in load_suite(suite, False)} for suite in {s for s, _ in wanted}}
    items = [(suite, name, *suites[suite][name]) for suite, name in wanted]
    print(f"[features plot] {len(items)} recordings", file=sys.stderr)
    fits = boundaries_bench._cached_fits(items, args.cache, "default")
    fig, axes = plt.subplots(len(items), 1, figsize=(12, 3 * len(items)), squeeze=False)
    for ax, (suite, name, x, truth), f in zip(axes[:, 0], items, fits):
        f["recording"] = x
        components = PCA(4).fit_transform(f["features"])
        steps = np.arange(len(components)) * f["stride"]
        for j in range(components.shape[1]):
            ax.plot(steps, components[:, j], lw=0.8, label=f"component {j + 1}")
        for c in truth:
            ax.axvline(c, color="k", ls="--", lw=1)
        for c in boundaries_bench._steps(f, boundaries_bench._state_count_path(f, args.states)):
            ax.axvline(c, color="r", alpha=0.6, lw=1)
        ax.set_title(f"{suite} {name}: features' principal components; truth dashed, the {args.states}-state path red")
        ax.set_xlabel("step")
    axes[0, 0].legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=80)
    print(args.out)
    return args.out


if __name__ == "__main__":
    main()
