"""Short demonstrations: DeepSegmenter on ``sp.datasets.grating_task``, and what its window does there.

Six reach → grate → retreat demonstrations (about 600 steps each; the grating is a 3 cm
oscillation of period 38-42 steps against strokes of 40 cm) are segmented one at a time and
all at once (as ``Skill`` segments them), with the window the library chooses and with two
fixed ones: the grating's period (40) and the shortest window (8). The truth is the two phase
boundaries of each demonstration. None of the five suites of ``segmentation.py`` has phases
this short against the window, so this checks what that table cannot: whether the default
window keeps phases apart when each lasts only a few of the strongest time scales.

Prints one JSON document (covering, F1, found/true change points, window, per setting) and a
Markdown table.

Usage: ``python benchmarks/segmentation_short_demos.py [--quick] [--seeds N] [--out FILE.json]``
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

import segpromp as sp
from _common import emit, emit_table
from segpromp.segmentation.metrics import covering, f1_score

WINDOWS = (None, 40, 8)  # the library's choice, the grating's period, the shortest window


def _scores(demos: list[np.ndarray], labels: list[np.ndarray], found: list[np.ndarray]) -> dict[str, Any]:
    truth = [np.flatnonzero(np.diff(lab)) + 1 for lab in labels]
    return {
        "covering": float(np.mean([covering(t, f, len(d)) for t, f, d in zip(truth, found, demos)])),
        "f1": float(np.mean([f1_score(t, f, len(d)) for t, f, d in zip(truth, found, demos)])),
        "found": int(sum(f.size for f in found)),
        "true": int(sum(t.size for t in truth)),
    }


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=3, help="demonstration sets (grating_task random_state 0 .. N-1)")
    parser.add_argument("--quick", action="store_true", help="one demonstration set")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.quick:
        args.seeds = 1
    results: dict[str, Any] = {}
    for window in WINDOWS:
        name = "default window" if window is None else f"window {window}"
        for mode in ("one at a time", "all at once"):
            rows, windows = [], []
            for seed in range(args.seeds):
                data = sp.datasets.grating_task(random_state=seed)
                if mode == "all at once":
                    seg = sp.DeepSegmenter(window=window, random_state=0, verbose=False).fit(data.demos)
                    found, used = seg.change_points_, [seg.window_]
                else:
                    fits = [sp.DeepSegmenter(window=window, random_state=0, verbose=False).fit(d) for d in data.demos]
                    found, used = [s.change_points_ for s in fits], [s.window_ for s in fits]
                rows.append(_scores(data.demos, data.labels, found))
                windows += used
            results[f"{name}, {mode}"] = {
                "covering": float(np.mean([r["covering"] for r in rows])),
                "f1": float(np.mean([r["f1"] for r in rows])),
                "found": sum(r["found"] for r in rows),
                "true": sum(r["true"] for r in rows),
                "windows": [int(min(windows)), int(max(windows))],
            }
            print(f"[short demos] {name}, {mode}: {results[f'{name}, {mode}']}", file=sys.stderr)
    out = emit({"seeds": args.seeds, "settings": results}, args.out)
    table = ["| DeepSegmenter | covering | F1 | found/true | window used |", "|---|---|---|---|---|"]
    for name, r in results.items():
        table.append(f"| {name} | {r['covering']:.3f} | {r['f1']:.3f} | {r['found']}/{r['true']} | {r['windows'][0]}-{r['windows'][1]} |")
    emit_table(table, args.out)
    return out


if __name__ == "__main__":
    main()
