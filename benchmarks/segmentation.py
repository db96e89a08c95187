"""Segmentation without the number of segments: DeepSegmenter against the peers, measured side by side.

Methods: ``DeepSegmenter`` and ``SpectralSegmenter`` (segpromp), ``PeakKMeansSegmenter`` (the
paper's Algorithm 3), ClaSP (claspy ``BinaryClaSPSegmentation()`` defaults) and ruptures
(``KernelCPD(kernel="rbf")``, ``pen=10``, z-normalised channels). Suites:

* ``paper``: the paper's trajectories (``paper_trajectory``, seeds 0..19);
* ``grating``: the 12 real KUKA carrot-grating demonstrations (``../shared/data/grating``);
* ``tssb``: the 40 Time Series Segmentation Benchmark series (``../shared/data/tssb``);
* ``basicmotions``: the 20 BasicMotions smart-watch recordings, 6-D (``../shared/data/basicmotions``);
* ``synthetic``: ``synthetic_task`` recordings, 7-D, of 5 000 steps (5 segments), 20 000 (10)
  and 100 000 (32), seeds 0 and 1 each (``synthetic_100k`` alone: the 100 000-step ones);
* ``synthetic_wide``: ``synthetic_task`` recordings of more channels and states, shaped like the
  kinds issue 14 names: 3 000 steps, 12-D, 6 segments of 4 states (short exercise sequences);
  20 000 steps, 20-D, 15 segments of 5 states (motion capture); 60 000 steps, 26-D,
  40 segments of 6 states (long bimanual manipulation); seeds 0, 1 and 2 each.
* ``reach_hold``: ``synthetic_task(kinds=("hold", "reach"))``, minimum-jerk moves between holds, as
  a pick-and-place or kinesthetic-teaching recording without any oscillation (added on 2026-12-24,
  after every default had been chosen: no default was fixed on it): 3 000 steps, 7-D,
  8 segments; 10 000 steps, 12-D, 16 segments; 30 000 steps, 26-D, 30 segments; segments of at
  least 100 steps (``period_range=(2, 50)``); seeds 0, 1 and 2 each.

Each method sees one recording at a time; scores are the TSSB's covering and F1 (margin 1 %),
means over the suite, the change points found against the true number (summed over the suite,
so that under- and over-segmentation show), and the wall-clock seconds for the whole suite. ``grating_joint``:
DeepSegmenter fitted on all 12 grating demonstrations at once, adjusted Rand index of its
state labels against the true phases; also with ``n_states`` given (2, 3, the library's choice
and the plain relative eigengap's), each demo's states in the order they occur. ``--scale``: one 100 000-step 7-D ``synthetic_task``
recording with 32 segments through DeepSegmenter, time and peak memory (the process's peak resident set growth, which sees
torch's allocations too), by default and with ``nearest_windows=True``, each in a fresh process.

Prints one JSON document and a Markdown table; ``--out FILE.json`` also writes the JSON
(and the table beside it, ``FILE.md``).

``--deep-seeds K`` (default 3) also runs DeepSegmenter with ``random_state`` 1 .. K-1 and
reports the spread of its covering (the table's row is ``random_state=0``).

Usage: ``python benchmarks/segmentation.py [--quick] [--scale] [--deep-seeds K] [--suites paper grating tssb basicmotions synthetic synthetic_wide reach_hold] [--methods ...] [--out FILE.json]``
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, Callable

import numpy as np

import segpromp as sp
from segpromp.datasets import real
from segpromp.segmentation.metrics import adjusted_rand, covering, f1_score

SUITES = ("paper", "grating", "tssb", "basicmotions", "synthetic", "synthetic_wide", "reach_hold")
SYNTHETIC = ((5_000, 5), (20_000, 10), (100_000, 32))
#: (steps, segments, channels, states) of the synthetic_wide recordings
SYNTHETIC_WIDE = ((3_000, 6, 12, 4), (20_000, 15, 20, 5), (60_000, 40, 26, 6))
#: (steps, segments, channels) of the reach_hold recordings
REACH_HOLD = ((3_000, 8, 7), (10_000, 16, 12), (30_000, 30, 26))


def reach_hold(n_steps: int, n_segments: int, n_dims: int, seed: int) -> tuple[np.ndarray, Any]:
    """One ``reach_hold`` recording and its truth: minimum-jerk moves between holds."""
    return sp.datasets.synthetic_task(n_steps, n_segments, n_dims=n_dims, period_range=(2.0, 50.0), kinds=("hold", "reach"), random_state=seed)
METHODS = ("deep", "spectral", "peaks_kmeans", "clasp", "ruptures_rbf")
#: run only when named: SpectralSegmenter with its amplitudes linear (the library's until 2026-12-24)
EXTRA_METHODS = ("spectral_linear_amplitudes",)


def progress(message: str) -> None:
    print(f"[segmentation bench] {message}", file=sys.stderr, flush=True)


def load_suite(name: str, quick: bool) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """``[(name, recording (T, D), true change points), ...]`` of one suite."""
    if name == "paper":
        seeds = range(5 if quick else 20)
        out = []
        for seed in seeds:
            _, y, truth = sp.datasets.paper_trajectory(random_state=seed)
            out.append((f"seed{seed}", y[:, None], truth.change_points))
        return out
    if name == "grating":
        data = real.load_grating()
        idx = range(0, 12, 4) if quick else range(12)
        return [(f"demo{i}", data.demos[i], data.change_points[i]) for i in idx]
    if name == "tssb":
        series = real.load_tssb()
        if quick:
            series = series[::8]
        return [(s.name, s.series[:, None], s.change_points) for s in series]
    if name == "basicmotions":
        recordings = real.load_basicmotions()
        if quick:
            recordings = recordings[::4]
        return [(r.name, r.y, r.change_points) for r in recordings]
    if name == "synthetic":
        out = []
        for n_steps, n_segments in SYNTHETIC[:2] if quick else SYNTHETIC:
            for seed in range(1 if quick else 2):
                y, truth = sp.datasets.synthetic_task(n_steps, n_segments, n_dims=7, random_state=seed)
                out.append((f"T{n_steps}_seed{seed}", y, truth.change_points))
        return out
    if name == "synthetic_wide":
        out = []
        for n_steps, n_segments, n_dims, n_states in SYNTHETIC_WIDE[:2] if quick else SYNTHETIC_WIDE:
            for seed in range(1 if quick else 3):
                y, truth = sp.datasets.synthetic_task(n_steps, n_segments, n_dims=n_dims, n_states=n_states, random_state=seed)
                out.append((f"D{n_dims}_T{n_steps}_seed{seed}", y, truth.change_points))
        return out
    if name == "reach_hold":
        out = []
        for n_steps, n_segments, n_dims in REACH_HOLD[:2] if quick else REACH_HOLD:
            for seed in range(1 if quick else 3):
                y, truth = reach_hold(n_steps, n_segments, n_dims, seed)
                out.append((f"D{n_dims}_T{n_steps}_seed{seed}", y, truth.change_points))
        return out
    raise ValueError(f"unknown suite {name!r}")


def _znorm(x: np.ndarray) -> np.ndarray:
    sd = x.std(axis=0)
    sd[sd == 0] = 1.0
    return (x - x.mean(axis=0)) / sd


class _LinearAmplitudeSpectral(sp.SpectralSegmenter):
    """SpectralSegmenter whose descriptors' amplitudes are linear, not ``log(a + ν)``."""

    @staticmethod
    def _features(scaled: list[np.ndarray], scales: tuple[int, int, int]) -> list[np.ndarray]:
        from segpromp.segmentation.features import local_descriptors

        w0, w1, w2 = scales
        return local_descriptors(scaled, w0, median_sizes=(2 * w0 + 1, 4 * w0 + 1), scales=(w1, w2))


def method_runner(name: str, seed: int = 0) -> Callable[[np.ndarray], np.ndarray]:
    """A function recording ``(T, D)`` -> predicted change points (``seed``: DeepSegmenter's random_state)."""
    if name == "deep":
        return lambda x: sp.DeepSegmenter(random_state=seed, verbose=False).fit(x).change_points_
    if name == "spectral":
        return lambda x: sp.SpectralSegmenter(random_state=0).fit(x).change_points_
    if name == "spectral_linear_amplitudes":
        return lambda x: _LinearAmplitudeSpectral(random_state=0).fit(x).change_points_
    if name == "peaks_kmeans":
        return lambda x: sp.PeakKMeansSegmenter(n_clusters=3, random_state=0).fit(x).change_points_
    if name == "clasp":
        from claspy.segmentation import BinaryClaSPSegmentation

        def clasp(x: np.ndarray) -> np.ndarray:
            series = x[:, 0] if x.shape[1] == 1 else x
            return np.asarray(BinaryClaSPSegmentation().fit_predict(series), dtype=np.intp)

        return clasp
    if name == "ruptures_rbf":
        import ruptures as rpt

        def rbf(x: np.ndarray) -> np.ndarray:
            bkps = rpt.KernelCPD(kernel="rbf").fit(_znorm(x)).predict(pen=10)
            return np.asarray(bkps[:-1], dtype=np.intp)

        return rbf
    raise ValueError(f"unknown method {name!r}")


#: every method gets the memory DeepSegmenter's target allows (issue 14: 2 GB at 100 000 x 7)
MEMORY_BUDGET = 2 * 2**30


def memory_needed(method: str, n_steps: int) -> int:
    """Bytes a method's ``T x T`` structure needs: ruptures' kernel cost builds every pairwise distance (SciPy ``pdist``)."""
    return 8 * n_steps * (n_steps - 1) // 2 if method == "ruptures_rbf" else 0


def run_suite(method: str, items: list[tuple[str, np.ndarray, np.ndarray]], seed: int = 0) -> dict[str, Any]:
    runner = method_runner(method, seed)
    covers, f1s, per_item, found, true = [], [], {}, 0, 0
    start = time.perf_counter()
    for name, x, true_cps in items:
        needed = memory_needed(method, x.shape[0])
        if needed > MEMORY_BUDGET:
            per_item[name] = {"not_run": f"needs {needed / 2**30:.1f} GiB for its T x T distances (budget {MEMORY_BUDGET / 2**30:.0f} GiB)"}
            progress(f"{method}: {name} not run ({per_item[name]['not_run']})")
            continue
        pred = np.asarray(runner(x), dtype=np.intp)
        pred = pred[(pred > 0) & (pred < x.shape[0])]
        n = x.shape[0]
        c, f = covering(true_cps, pred, n), f1_score(true_cps, pred, n)
        covers.append(c)
        f1s.append(f)
        found, true = found + int(pred.size), true + int(np.size(true_cps))
        per_item[name] = {"covering": round(c, 4), "f1": round(f, 4), "n_predicted": int(pred.size), "n_true": int(np.size(true_cps))}
    seconds = time.perf_counter() - start
    return {
        "covering": float(np.mean(covers)) if covers else float("nan"),
        "f1": float(np.mean(f1s)) if f1s else float("nan"),
        "found": found,
        "true": true,
        "seconds": seconds,
        "recordings_run": len(covers),
        "recordings": len(items),
        "per_recording": per_item,
    }


def grating_joint(quick: bool) -> dict[str, Any]:
    """DeepSegmenter on all grating demonstrations at once: ARI of states vs phases, covering."""
    data = real.load_grating()
    idx = list(range(0, 12, 2)) if quick else list(range(12))
    demos = [data.demos[i] for i in idx]
    start = time.perf_counter()
    seg = sp.DeepSegmenter(random_state=0, verbose=False).fit(demos)
    seconds = time.perf_counter() - start
    truth = np.concatenate([data.labels[i] for i in idx])
    covers = [covering(data.change_points[i], cp, d.shape[0]) for i, cp, d in zip(idx, seg.change_points_, demos)]
    from segmentation_boundaries import corrected_gaps

    # the number of states the plain relative eigengap, the library's until 2026-12-21, would choose
    relative = int(np.argmax(corrected_gaps(seg.spectral_info_["eigenvalues"], 0.0))) + 2
    by_states = {}
    for n_states in sorted({2, 3, int(seg.n_states_), relative}):
        # the library's own count is the fit above (the same clustering as asking for that count)
        fixed = seg if n_states == seg.n_states_ else sp.DeepSegmenter(n_states=n_states, random_state=0, verbose=False).fit(demos)
        by_states[n_states] = {
            "adjusted_rand": float(adjusted_rand(truth, np.concatenate(fixed.labels_))),
            # each demo's states in the order they occur
            "sequences": ["".join(str(lab[c]) for c in np.r_[0, np.flatnonzero(np.diff(lab)) + 1]) for lab in fixed.labels_],
        }
    return {
        "adjusted_rand": float(adjusted_rand(truth, np.concatenate(seg.labels_))),
        "covering": float(np.mean(covers)),
        "n_states": int(seg.n_states_),
        "relative_gap_states": relative,
        "seconds": seconds,
        "by_states": by_states,
    }


def _memory_bytes(field: str) -> int:
    """``VmRSS`` (resident now) or ``VmHWM`` (its peak) of this process, from /proc: unlike
    ``getrusage``'s maximum, the peak belongs to this process image alone (a spawned
    process does not inherit its parent's)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1]) * 1024  # reported in kB
    raise RuntimeError(f"/proc/self/status has no {field}")


def scale_check(n_steps: int = 100_000, nearest_windows: bool = False) -> dict[str, Any]:
    """One long 7-D ``synthetic_task`` recording of 32 phases through DeepSegmenter (``nearest_windows``: its option)."""
    x, truth = sp.datasets.synthetic_task(n_steps, n_segments=32, n_dims=7, random_state=0)
    true_cps = truth.change_points
    rss_before = _memory_bytes("VmRSS")
    start = time.perf_counter()
    seg = sp.DeepSegmenter(random_state=0, verbose=False, nearest_windows=nearest_windows).fit(x)
    seconds = time.perf_counter() - start
    return {
        "n_steps": n_steps,
        "n_dims": 7,
        "seconds": seconds,
        "peak_rss_growth_mb": (_memory_bytes("VmHWM") - rss_before) / 2**20,
        "peak_rss_mb": _memory_bytes("VmHWM") / 2**20,
        "covering": covering(true_cps, seg.change_points_, n_steps),
        "found": int(seg.change_points_.size),
        "true": int(true_cps.size),
        "targets": {"seconds": 120, "peak_mb": 2048},
    }


def markdown(results: dict[str, Any]) -> str:
    suites = [s for s in SUITES if s in results["suites"]]
    head = "| method | " + " | ".join(f"{s} covering | {s} F1 | {s} found/true | {s} s" for s in suites) + " |"
    sep = "|---|" + "---|---|---|---|" * len(suites)
    rows = [head, sep]
    for method in [m for m in (*METHODS, *EXTRA_METHODS) if any(m in results["suites"][s] for s in suites)]:
        cells = []
        for s in suites:
            r = results["suites"][s].get(method)
            partial = "" if r is None or r.get("recordings_run", r.get("recordings")) == r.get("recordings") else f" ({r['recordings_run']} of {r['recordings']} run)"
            cells.append(
                "—|—|—|—" if r is None
                else f"{r['covering']:.3f}{partial} | {r['f1']:.3f} | {r['found']}/{r['true']} | {r['seconds']:.1f}"
            )
        rows.append(f"| {method} | " + " | ".join(cells) + " |")
    spreads = [
        f"{s} {r['deep_seeds']['mean']:.3f} ({r['deep_seeds']['min']:.3f}-{r['deep_seeds']['max']:.3f})"
        for s, r in ((s, results["suites"][s]) for s in suites) if "deep_seeds" in r
    ]
    if spreads:
        n_seeds = len(next(r["deep_seeds"] for r in results["suites"].values() if "deep_seeds" in r)["covering_per_seed"])
        rows.append("")
        rows.append(f"DeepSegmenter covering over random_state 0..{n_seeds - 1}, mean (min-max): " + ", ".join(spreads))
    if "grating_joint" in results:
        j = results["grating_joint"]
        rows.append("")
        rows.append(
            f"DeepSegmenter on all grating demos at once: ARI {j['adjusted_rand']:.3f}, "
            f"covering {j['covering']:.3f}, {j['n_states']} states, {j['seconds']:.1f} s; the plain relative gap "
            f"would choose {j['relative_gap_states']}; with n_states given: "
            + "; ".join(f"{k} states ARI {v['adjusted_rand']:.3f}, sequences {' '.join(v['sequences'])}" for k, v in j["by_states"].items())
        )
    for key, what in (("scale", "Scale"), ("scale_nearest_windows", "Scale with nearest_windows=True")):
        if key in results:
            s = results[key]
            rows.append(
                f"{what}: {s['n_steps']} x {s['n_dims']} in {s['seconds']:.1f} s, peak RSS growth "
                f"{s['peak_rss_growth_mb']:.0f} MB (peak RSS {s['peak_rss_mb']:.0f} MB), covering {s['covering']:.3f}, "
                f"change points found/true {s['found']}/{s['true']}"
            )
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="a few recordings per suite")
    parser.add_argument("--scale", action="store_true", help="also time a 100 000-step 7-D recording")
    parser.add_argument("--suites", nargs="*", choices=SUITES, default=list(SUITES))
    parser.add_argument("--methods", nargs="*", choices=METHODS + EXTRA_METHODS, default=list(METHODS))
    parser.add_argument("--out", type=Path, default=None, help="write the JSON here (and the table as .md)")
    parser.add_argument("--deep-seeds", type=int, default=3,
                        help="also run DeepSegmenter with random_state 1 .. K-1 and report the covering's spread")
    args = parser.parse_args(argv)

    results: dict[str, Any] = {"quick": args.quick, "suites": {}}
    for suite in args.suites:
        items = load_suite(suite, args.quick)
        results["suites"][suite] = {}
        for method in args.methods:
            progress(f"{suite}: {method} on {len(items)} recordings")
            results["suites"][suite][method] = run_suite(method, items)
        ref = results["suites"][suite]
        if "deep" in ref and args.deep_seeds > 1:
            covers = [ref["deep"]["covering"]]
            for seed in range(1, args.deep_seeds):
                progress(f"{suite}: deep with random_state={seed}")
                covers.append(run_suite("deep", items, seed)["covering"])
            ref["deep_seeds"] = {
                "covering_per_seed": covers, "mean": float(np.mean(covers)),
                "min": float(np.min(covers)), "max": float(np.max(covers)),
            }
        if "deep" in ref and "clasp" in ref:
            ref["deep_vs_clasp_time_ratio"] = ref["deep"]["seconds"] / max(ref["clasp"]["seconds"], 1e-9)
    if "grating" in args.suites and "deep" in args.methods:
        progress("grating: DeepSegmenter on all demonstrations at once")
        results["grating_joint"] = grating_joint(args.quick)
    if args.scale:
        progress("scale: 100 000 x 7 recording (in a fresh process, so that its peak memory is its own)")
        for key, nearest in (("scale", False), ("scale_nearest_windows", True)):
            with ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn")) as pool:
                results[key] = pool.submit(scale_check, 100_000, nearest).result()
    table = markdown(results)
    print(json.dumps(results, indent=2))
    print(table)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(results, indent=2))
        args.out.with_suffix(".md").write_text(table + "\n")
    return results


if __name__ == "__main__":
    main()
    sys.exit(0)
