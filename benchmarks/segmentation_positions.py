"""Phases told apart by where the motion is, or by what it does: DeepSegmenter with and without the local level.

DeepSegmenter's raw descriptors leave out the local level (since 2026-12-24): a movement
primitive is the same wherever it is performed, and the windows the GRU reads still hold where
the motion is. This checks what that costs where position is all that tells phases apart, and
what it gives where it is not, on three synthetic 2-D recordings of 24 phases (12 kinds, each
twice, in random order; noise 0.02):

* ``holds_jumps``: 12 holds at 12 positions on a circle, 120 steps each, joined by jumps (only
  the position tells them apart);
* ``amplitudes``: one oscillation (period 12) at 12 amplitudes, 120 steps each (only what the
  motion does tells them apart);
* ``holds_reaches``: the 12 holds joined by minimum-jerk reaches of 40 steps (a robot visiting
  waypoints with a fixed dwell time; the truth is every start and end of a reach).

Each is segmented at ``random_state`` 0..N-1 by the library and by the library with the level
back among the raw descriptors (``segmentation_boundaries._LogAmplitudes``, the rows until
2026-12-24). Prints one JSON document (per recording and rows: the number of states, covering,
found/true change points and the window, per seed) and a Markdown table.

Usage: ``python benchmarks/segmentation_positions.py [--quick] [--seeds N] [--out FILE.json]``
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

import segpromp as sp
from _common import emit, emit_table
from segmentation_boundaries import _LogAmplitudes
from segpromp.segmentation.metrics import covering

HOLD, REACH, PERIOD = 120, 40, 12


def recording(kind: str) -> tuple[np.ndarray, np.ndarray]:
    """One of the three recordings (see the module docstring) and its true change points."""
    rng = np.random.default_rng(0)
    order = np.concatenate([rng.permutation(12), rng.permutation(12)])
    angles = 2 * np.pi * order / 12
    positions = 3.0 * np.column_stack([np.cos(angles), np.sin(angles)])
    if kind == "holds_jumps":
        x = np.repeat(positions, HOLD, axis=0)
        truth = np.arange(HOLD, x.shape[0], HOLD)
    elif kind == "amplitudes":
        t = np.arange(HOLD)
        cycle = np.column_stack([np.sin(2 * np.pi * t / PERIOD), np.cos(2 * np.pi * t / PERIOD)])
        x = np.concatenate([0.25 * 1.4**k * cycle for k in order])
        truth = np.arange(HOLD, x.shape[0], HOLD)
    elif kind == "holds_reaches":
        s = np.linspace(0.0, 1.0, REACH)[:, None]
        jerk = 10 * s**3 - 15 * s**4 + 6 * s**5  # minimum-jerk profile
        parts = [np.repeat(positions[:1], HOLD, axis=0)]
        for a, b in zip(positions[:-1], positions[1:]):
            parts += [a + (b - a) * jerk, np.repeat(b[None], HOLD, axis=0)]
        x = np.concatenate(parts)
        truth = np.cumsum([HOLD] + [REACH, HOLD] * (len(positions) - 1))[:-1]
    else:
        raise ValueError(f"unknown recording {kind!r}")
    return x + 0.02 * rng.standard_normal(x.shape), truth


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=4, help="DeepSegmenter random_state 0 .. N-1")
    parser.add_argument("--quick", action="store_true", help="one seed")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.quick:
        args.seeds = 1
    models = {"library": sp.DeepSegmenter, "with_level": _LogAmplitudes}
    results: dict[str, Any] = {}
    for kind in ("holds_jumps", "amplitudes", "holds_reaches"):
        x, truth = recording(kind)
        for rows, model in models.items():
            runs = []
            for seed in range(args.seeds):
                seg = model(random_state=seed, verbose=False).fit(x)
                runs.append({"n_states": int(seg.spectral_info_["n_states"]), "covering": float(covering(truth, seg.change_points_, x.shape[0])),
                             "found": int(seg.change_points_.size), "true": int(truth.size), "window": int(seg.window_)})
            results.setdefault(kind, {})[rows] = runs
    out = emit({"seeds": args.seeds, "results": results}, args.out)
    table = ["| recording | rows | states | covering | found / true | window |", "|---|---|---|---|---|---|"]
    for kind, by_rows in results.items():
        for rows, runs in by_rows.items():
            table.append(f"| {kind} | {rows} | " + " / ".join(str(r["n_states"]) for r in runs) + " | " + " / ".join(f"{r['covering']:.3f}" for r in runs)
                         + " | " + " / ".join(f"{r['found']}/{r['true']}" for r in runs) + " | " + " / ".join(str(r["window"]) for r in runs) + " |")
    emit_table(table, args.out)
    return out


if __name__ == "__main__":
    main()
