"""ProMP core against movement_primitives 0.9.1, plus the LASA prediction check.

Prints one JSON document:

* ``speed``: fitting and conditioning + mean + variance, N = 50, T = 1000, D = 7, K = 20,
  segpromp and movement_primitives timed in the same run (best of ``--repeat``), and the ratios;
* ``scale``: N = 500, T = 5000, D = 7: fit + condition + mean + variance time and peak
  memory allocated beyond the input array (tracemalloc, which sees NumPy's allocations);
* ``lasa``: leave-one-out on the 30 LASA shapes: learn from six demonstrations, condition on
  20 points observed in the first 40 % of the held-out one, predict the remaining 60 %;
  the median over shapes of the error ratio posterior / prior mean.

Usage: ``python benchmarks/promp.py [--quick] [--out FILE.json]``
"""

from __future__ import annotations

import argparse
import sys
import time
import tracemalloc
from pathlib import Path
from typing import Any, Callable

import numpy as np

import segpromp as sp
from _common import emit


def progress(message: str) -> None:
    print(f"[promp bench] {message}", file=sys.stderr, flush=True)


def synthetic_demos(n_demos: int, n_steps: int, n_dims: int, seed: int = 0) -> np.ndarray:
    """Smooth demonstrations: random mixtures of sinusoids per dimension, with noise."""
    rng = np.random.default_rng(seed)
    z = np.linspace(0.0, 1.0, n_steps)
    amplitude = rng.normal(1.0, 0.2, (n_demos, 1, n_dims))
    phase = rng.normal(0.0, 0.3, (n_demos, 1, n_dims))
    freq = np.arange(1, n_dims + 1)[None, None, :]
    clean = amplitude * np.sin(2 * np.pi * freq * z[None, :, None] / 2 + phase) + z[None, :, None]
    return clean + rng.normal(0.0, 0.01, clean.shape)


def best_time(function: Callable[[], Any], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def speed(repeat: int) -> dict[str, Any]:
    from movement_primitives.promp import ProMP as PeerProMP

    n_demos, n_steps, n_dims, n_basis = 50, 1000, 7, 20
    Y = synthetic_demos(n_demos, n_steps, n_dims)
    T = np.linspace(0.0, 1.0, n_steps)
    via = Y[0, n_steps // 2]
    z_via = float(T[n_steps // 2])

    def peer_fit() -> Any:
        peer = PeerProMP(n_dims=n_dims, n_weights_per_dim=n_basis)
        weights = np.array([peer.weights(T, y) for y in Y])
        peer.from_weight_distribution(weights.mean(axis=0), np.cov(weights, rowvar=False))
        return peer

    def ours_fit() -> Any:
        return sp.ProMP(n_basis=n_basis).fit(Y)

    progress("fit: movement_primitives")
    peer_fit_s = best_time(peer_fit, repeat)
    progress("fit: segpromp")
    ours_fit_s = best_time(ours_fit, repeat)
    peer, ours = peer_fit(), ours_fit()

    def peer_condition() -> Any:
        conditioned = peer.condition_position(via, t=z_via)
        return conditioned.mean_trajectory(T), conditioned.var_trajectory(T)

    def ours_condition() -> Any:
        conditioned = ours.condition(z_via, via)
        return conditioned.mean(sp.phase_grid(n_steps)), conditioned.var(sp.phase_grid(n_steps))

    progress("condition + mean + var: movement_primitives")
    peer_cond_s = best_time(peer_condition, max(1, repeat // 2))
    progress("condition + mean + var: segpromp")
    ours_cond_s = best_time(ours_condition, repeat)
    peer_mean, _ = peer_condition()
    ours_mean, _ = ours_condition()
    return {
        "setting": {"n_demos": n_demos, "n_steps": n_steps, "n_dims": n_dims, "n_basis": n_basis},
        "fit_seconds": {"segpromp": ours_fit_s, "movement_primitives": peer_fit_s},
        "fit_speedup": peer_fit_s / ours_fit_s,
        "condition_mean_var_seconds": {"segpromp": ours_cond_s, "movement_primitives": peer_cond_s},
        "condition_mean_var_speedup": peer_cond_s / ours_cond_s,
        "via_point_error": {
            "segpromp": float(np.abs(ours_mean[n_steps // 2] - via).max()),
            "movement_primitives": float(np.abs(peer_mean[n_steps // 2] - via).max()),
        },
        "targets": {"fit_speedup": 30.0, "condition_mean_var_speedup": 100.0},
    }


def scale(n_demos: int, n_steps: int) -> dict[str, Any]:
    n_dims = 7
    progress(f"scale: generating N={n_demos}, T={n_steps}, D={n_dims}")
    Y = synthetic_demos(n_demos, n_steps, n_dims, seed=1)

    def run() -> None:
        model = sp.ProMP(n_basis=20).fit(Y)
        conditioned = model.condition([0.0, 1.0], Y[0, [0, -1]])
        conditioned.mean(sp.phase_grid(n_steps))
        conditioned.var(sp.phase_grid(n_steps))

    sp.ProMP  # noqa: B018 - import the module (and scikit-learn) before the clock starts
    seconds = best_time(run, 3)
    # Memory in a separate run: tracemalloc sees NumPy's allocations but slows the clock.
    tracemalloc.start()
    run()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return {
        "setting": {"n_demos": n_demos, "n_steps": n_steps, "n_dims": n_dims, "n_basis": 20},
        "input_mb": Y.nbytes / 1e6,
        "fit_condition_mean_var_seconds": seconds,
        "peak_mb_beyond_input": peak / 1e6,
        "targets": {"seconds": 2.0, "peak_mb_beyond_input": 400.0},
    }


def lasa(max_shapes: int | None) -> dict[str, Any]:
    shapes = sp.datasets.lasa_shapes()[:max_shapes]
    ratios = {}
    for index, shape in enumerate(shapes):
        progress(f"lasa {index + 1}/{len(shapes)}: {shape}")
        demos, times = sp.datasets.load_lasa(shape)
        prior_errors, posterior_errors = [], []
        for held in range(len(demos)):
            train = [d for i, d in enumerate(demos) if i != held]
            train_t = [t for i, t in enumerate(times) if i != held]
            model = sp.ProMP(n_basis=20).fit(train, t=train_t)
            z = sp._validation.times_to_phase(np.asarray(times[held], dtype=float))
            truth = demos[held]
            split = int(0.4 * len(z))
            observed = np.linspace(0, split - 1, 20).astype(int)
            posterior = model.condition(z[observed], truth[observed], var=model.noise_var_[None, :].repeat(20, 0))
            rest = z[split:]
            prior_errors.append(np.sqrt(np.mean((model.mean(rest) - truth[split:]) ** 2)))
            posterior_errors.append(np.sqrt(np.mean((posterior.mean(rest) - truth[split:]) ** 2)))
        ratios[shape] = float(np.mean(posterior_errors) / np.mean(prior_errors))
    values = np.array(list(ratios.values()))
    return {
        "protocol": "leave one out; condition on 20 points of the first 40% (var = noise_var_); RMSE of the remaining 60%",
        "median_ratio_posterior_over_prior": float(np.median(values)),
        "shapes_improved": int(np.sum(values < 1.0)),
        "n_shapes": len(values),
        "ratio_per_shape": ratios,
    }


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="fewer repeats, smaller scale run, 5 LASA shapes")
    parser.add_argument("--out", type=Path, help="also write the JSON here")
    args = parser.parse_args(argv)
    result = {
        "benchmark": "promp",
        "speed": speed(repeat=2 if args.quick else 5),
        "scale": scale(100, 1000) if args.quick else scale(500, 5000),
        "lasa": lasa(5 if args.quick else None),
    }
    return emit(result, args.out)


if __name__ == "__main__":
    main()
