"""Which windows a robust spectral background would change: DeepSegmenter's window with and without it.

``features.dominant_period`` calls a frequency a period where the smoothed periodogram stands out
from red noise (an AR(1) spectrum fitted by the lag-one autocorrelation) and is a local peak. A
spectrum that is red but not AR(1)-red stands out everywhere: 12 holds at random positions joined
by regularly timed reaches (``segmentation_positions.py``, ``holds_reaches``) have a ratio of 7-12
over the AR(1) null on nearly every bin from 6 to 45 cycles, against a Bonferroni level of about 4,
and the peak rule picks one local bump: a "period" of 123 steps, which is neither the motion's nor
its timing's (160), and with which DeepSegmenter finds no change point. Mann & Lees (1996) estimate
the background robustly instead, with a median-smoothed spectrum. This script adds that second
requirement, the smoothed periodogram above its running median over ``B`` smoothing bands by the
same level, and lists every recording of the development suites (and the 12 grating demos together,
and the three recordings of ``segmentation_positions.py``) whose window would change, for each
``B`` asked (``--bands``; 0: a twentieth of the frequency bins, as Mann & Lees' 5 % of the band).
It fits nothing: the windows alone.

Prints one JSON document (per width: the recordings whose window changes, before and after) and a
Markdown table.

Usage: ``python benchmarks/period_background.py [--bands B ...] [--out FILE.json]``
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any
from unittest import mock

import numpy as np
from scipy.ndimage import median_filter

import segmentation_positions
from _common import emit, emit_table
from segmentation import SUITES, load_suite
from segpromp.datasets import real
from segpromp.segmentation import features
from segpromp.segmentation.deep import _z_scored, default_window


def _robust_period(bands: int) -> Any:
    """``features._red_noise_period`` with the periodogram also above its running median over ``bands`` smoothing bands."""

    def period(x: np.ndarray, alpha: float, smoothing: int) -> float | None:
        test = features._red_noise_ratio(x, smoothing)
        if test is None or not np.any(test.tested):
            return None
        ratio, threshold = features._line_ratios(test, alpha, smoothing)
        width = 2 * smoothing + 1
        size = bands * width if bands > 0 else max(width, (test.power.size // 20) | 1)
        ratio = np.where(test.power > threshold * median_filter(test.power, size=size, mode="nearest"), ratio, 0.0)
        best = int(np.argmax(ratio))
        return 1.0 / test.freqs[best] if ratio[best] > threshold else None

    return period


def window(recordings: list[np.ndarray]) -> int:
    """DeepSegmenter's default window for ``recordings`` (``deep.default_window`` of them z-scored)."""
    return default_window(_z_scored(recordings))


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--bands", nargs="+", type=int, default=[5, 15, 41, 0], help="running-median widths, in smoothing bands (0: a twentieth of the bins)")
    parser.add_argument("--quick", action="store_true", help="the first width only")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    bands = args.bands[:1] if args.quick else args.bands
    items = [(f"{suite}:{name}", [x.reshape(len(x), -1)]) for suite in SUITES for name, x, _ in load_suite(suite, False)]
    items.append(("grating, 12 demos at once", list(real.load_grating().demos)))
    items += [(f"positions:{kind}", [segmentation_positions.recording(kind)[0]]) for kind in ("holds_jumps", "amplitudes", "holds_reaches")]
    library = {name: window(recordings) for name, recordings in items}
    results: dict[str, Any] = {}
    for b in bands:
        with mock.patch.object(features, "_red_noise_period", _robust_period(b)):
            changed = {name: [library[name], w] for name, recordings in items if (w := window(recordings)) != library[name]}
        results[str(b)] = {"changed": changed, "n_changed": len(changed), "n_recordings": len(items)}
    out = emit({"bands": bands, "results": results}, args.out)
    table = ["| bands | windows changed | which (library -> robust) |", "|---|---|---|"]
    for b, r in results.items():
        table.append(f"| {b} | {r['n_changed']} of {r['n_recordings']} | " + ", ".join(f"{k} {a} -> {w}" for k, (a, w) in r["changed"].items()) + " |")
    emit_table(table, args.out)
    return out


if __name__ == "__main__":
    main()
