"""Contextual ProMPs, online adaptation and obstacle avoidance (issue 5 targets).

Prints one JSON document:

* ``context``: a task whose trajectories depend non-linearly on a 2-D context (frequency and
  amplitude of one dimension, a context-dependent curvature of the other), with demonstration
  variability the context does not explain. Held-out contexts: RMSE of the predicted mean
  against the noise-free trajectory for ``method="gp"`` and the classic ``method="linear"``
  (targets: gp at least 4x lower; the gp ±2σ band with noise covers 85-99 % of the held-out
  noisy samples).
* ``disturbance``: executions of the disturbed paper trajectory (an obstacle scales the motion
  from an onset in [0.3, 0.55] on by uniform(-1, 1)), adapted online step by step; after 60 %
  observed, RMSE of the predicted remainder (adapted / unadapted) against the truth (target:
  at least 2x closer), plus the built-in demo case (onset 0.4, factor 0.5).
* ``drift`` (issue 17): a ProMP of 40 demonstrations of ``a sin(t)``, ``a`` uniform in 0.7-1.3;
  executions at an amplitude of that range, disturbed from an onset uniform in 20-50 % in a way
  no demonstration showed (``scale``: times uniform(0.3, 0.7), the issue's protocol; ``offset``;
  ``slowed``: half speed) or not (``none``); 20 of each, 60 % observed. Remainder RMSE,
  unadapted over ``drift="auto"`` (target at least 2x on ``scale``) and over exact conditioning;
  ``auto`` over exact on ``none`` (no harm: at most 1.1); the detector: fraction of disturbed
  executions where it fires within 5 % of the movement after the onset (target 90 %) and of
  undisturbed ones where it fires at all (target at most 5 %).
* ``replanning``: ``OnlineAdapter.avoid`` for D = 3, K = 20 and three obstacles (target 10 ms).
* ``latency``: D = 7, K = 20: one ``OnlineAdapter.update`` with all dimensions observed,
  median and 99th percentile (targets 100 µs and 1 ms), BLAS limited to one thread as in a
  control loop; the peer figure is movement_primitives 0.9.1 ``condition_position`` for one
  via-point, timed in the same run; ``ProMP.condition`` for one point for reference.
* ``avoidance``: a 2-D model (K = 20) and three obstacles on its path, 200 phases checked:
  ``avoid_obstacles`` time (target 50 ms) and its Mahalanobis distance, against SciPy's SLSQP
  on the same weight-space problem (all distance constraints at once), in the same run.

Usage: ``python benchmarks/context_adapt.py [--quick] [--out FILE.json]``
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

import segpromp as sp
from _common import emit
from segpromp.adapt_demo import amplitude_family, disturbed_paper_family, disturbed_paper_trajectory


def progress(message: str) -> None:
    print(f"[context_adapt bench] {message}", file=sys.stderr, flush=True)


# ------------------------------------------------------------------ contextual ProMPs
def context_task(n: int, rng: np.random.RandomState, n_steps: int = 100) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contexts ``c ∈ [0, 1]²`` and trajectories that depend non-linearly on them.

    ``y0 = (1 + c1) sin(2π z (0.5 + 1.5 c0))``, ``y1 = cos(π (c0 + c1) z)``; each demonstration
    is also scaled by ``1 + N(0, 0.05²)`` and gets ``N(0, 0.03²)`` noise per step.
    """
    c = rng.uniform(0.0, 1.0, (n, 2))
    z = np.linspace(0.0, 1.0, n_steps)
    clean = np.stack(
        [
            np.sin(2 * np.pi * z[None] * (0.5 + 1.5 * c[:, :1])) * (1 + c[:, 1:]),
            np.cos(np.pi * (c[:, :1] + c[:, 1:]) * z[None]),
        ],
        axis=-1,
    )
    noisy = clean * (1 + 0.05 * rng.normal(size=(n, 1, 1))) + 0.03 * rng.normal(size=clean.shape)
    return c, clean, noisy


def context(n_train: int, n_test: int) -> dict[str, Any]:
    rng = np.random.RandomState(0)
    c, _, Y = context_task(n_train, rng)
    c_test, clean_test, noisy_test = context_task(n_test, rng)
    out: dict[str, Any] = {"n_train": n_train, "n_test": n_test, "n_steps": 100, "n_basis": 15}
    for method in ("gp", "linear"):
        progress(f"context: fit {method}")
        start = time.perf_counter()
        model = sp.ContextualProMP(n_basis=15, method=method, random_state=0).fit(Y, c)
        fit_s = time.perf_counter() - start
        errors, covered = [], []
        start = time.perf_counter()
        for ci, clean, noisy in zip(c_test, clean_test, noisy_test):
            prediction = model.predict(ci)
            mean, std = prediction.mean(sp.phase_grid(100)), np.sqrt(prediction.var(sp.phase_grid(100), noise=True))
            errors.append(float(np.sqrt(np.mean((mean - clean) ** 2))))
            covered.append(float(np.mean(np.abs(noisy - mean) <= 2 * std)))
        out[method] = {
            "rmse": float(np.mean(errors)),
            "band_coverage": float(np.mean(covered)),
            "fit_s": fit_s,
            "predict_ms": 1e3 * (time.perf_counter() - start) / n_test,
        }
    out["error_ratio_linear_over_gp"] = out["linear"]["rmse"] / out["gp"]["rmse"]
    out["targets"] = {"error_ratio_min": 4.0, "coverage_range": [0.85, 0.99]}
    return out


# ------------------------------------------------------------------ disturbance tracking
def remainder_errors(promp: sp.ProMP, executed: np.ndarray, clean: np.ndarray, fraction: float = 0.6) -> tuple[float, float]:
    z = np.linspace(0.0, 1.0, executed.size)
    n_observed = int(round(fraction * executed.size))
    adapter = sp.OnlineAdapter(promp)
    for zi, yi in zip(z[:n_observed], executed[:n_observed]):
        adapter.update(zi, yi[None])
    rest = z[n_observed:]
    prior = float(np.sqrt(np.mean((promp.mean(rest)[:, 0] - clean[n_observed:]) ** 2)))
    adapted = float(np.sqrt(np.mean((adapter.mean(rest)[:, 0] - clean[n_observed:]) ** 2)))
    return prior, adapted


def disturbance(n_runs: int) -> dict[str, Any]:
    progress("disturbance: learning the ProMP from 40 disturbed paper trajectories")
    _, Y, _ = disturbed_paper_family(40, 1000, random_state=1)
    promp = sp.ProMP(n_basis=20).fit(Y[:, :, None])
    rng = np.random.RandomState(2)
    ratios, priors, adapted = [], [], []
    for run in range(n_runs):
        progress(f"disturbance: execution {run + 1}/{n_runs}")
        _, executed, clean = disturbed_paper_trajectory(1000, rng.uniform(0.3, 0.55), rng.uniform(-1.0, 1.0), random_state=rng)
        p, a = remainder_errors(promp, executed, clean)
        priors.append(p)
        adapted.append(a)
        ratios.append(p / a)
    _, executed, clean = disturbed_paper_trajectory(1000, 0.4, 0.5, random_state=3)
    demo_prior, demo_adapted = remainder_errors(promp, executed, clean)
    return {
        "n_runs": n_runs,
        "observed_fraction": 0.6,
        "median_ratio_unadapted_over_adapted": float(np.median(ratios)),
        "fraction_of_runs_at_least_2x": float(np.mean(np.array(ratios) >= 2.0)),
        "min_ratio": float(np.min(ratios)),
        "median_rmse_unadapted": float(np.median(priors)),
        "median_rmse_adapted": float(np.median(adapted)),
        "demo_case": {"onset": 0.4, "factor": 0.5, "rmse_unadapted": demo_prior, "rmse_adapted": demo_adapted,
                      "ratio": demo_prior / demo_adapted},
        "target_ratio_min": 2.0,
    }


# ------------------------------------------------------------------ disturbances no demonstration showed
def disturbed_execution(kind: str, rng: np.random.RandomState, n_steps: int = 1000) -> tuple[np.ndarray, np.ndarray, float]:
    """One execution at an amplitude of the demonstrated range, disturbed from an onset uniform in 20-50 %.

    ``scale``: the motion is multiplied by uniform(0.3, 0.7) (the issue's protocol); ``offset``: it is
    shifted by ±uniform(0.3, 0.7); ``slowed``: its phase runs at half speed; ``none``: undisturbed.
    Returns the noisy execution, the clean one and the onset (as a fraction of the movement).
    """
    t = np.linspace(0.0, 4 * np.pi, n_steps)
    amplitude, onset = rng.uniform(0.7, 1.3), rng.uniform(0.2, 0.5)
    k = int(round(onset * n_steps))
    clean = amplitude * np.sin(t)
    if kind == "scale":
        clean[k:] *= rng.uniform(0.3, 0.7)
    elif kind == "offset":
        clean[k:] += rng.choice([-1.0, 1.0]) * rng.uniform(0.3, 0.7)
    elif kind == "slowed":
        clean[k:] = amplitude * np.sin(t[k] + 0.5 * (t[k:] - t[k]))
    return clean + 0.1 * rng.normal(size=n_steps), clean, onset


def drift(n_runs: int) -> dict[str, Any]:
    """Issue 17: a ProMP of 40 amplitude demonstrations, executions it never saw; observe 60 %."""
    _, demos, _ = amplitude_family(40, 1000, random_state=0)
    promp = sp.ProMP(n_basis=20).fit(demos[:, :, None])
    z = sp.phase_grid(1000)
    observed = 600
    out: dict[str, Any] = {"n_runs": n_runs, "observed_fraction": 0.6, "n_demos": 40, "n_basis": 20}
    for seed, kind in enumerate(["none", "scale", "offset", "slowed"]):
        rng = np.random.RandomState(10 + seed)
        ratios, exact_ratios, harm, detected, alarmed = [], [], [], [], []
        for run in range(n_runs):
            progress(f"drift: {kind} execution {run + 1}/{n_runs}")
            y, clean, onset = disturbed_execution(kind, rng)
            auto, exact = sp.OnlineAdapter(promp, drift="auto"), sp.OnlineAdapter(promp)
            for zi, yi in zip(z[:observed], y[:observed]):
                auto.update(zi, yi[None])
                exact.update(zi, yi[None])
            rest, truth = z[observed:], clean[observed:]
            unadapted = float(np.sqrt(np.mean((promp.mean(rest)[:, 0] - truth) ** 2)))
            error_auto = float(np.sqrt(np.mean((auto.mean(rest)[:, 0] - truth) ** 2)))
            error_exact = float(np.sqrt(np.mean((exact.mean(rest)[:, 0] - truth) ** 2)))
            ratios.append(unadapted / error_auto)
            exact_ratios.append(unadapted / error_exact)
            harm.append(error_auto / error_exact)
            alarms = [zi for zi, _ in auto.events_]
            alarmed.append(bool(alarms))
            detected.append(any(onset <= zi <= onset + 0.05 for zi in alarms))
        entry = {
            "median_ratio_unadapted_over_auto": float(np.median(ratios)),
            "median_ratio_unadapted_over_exact": float(np.median(exact_ratios)),
            "median_ratio_auto_over_exact": float(np.median(harm)),
        }
        if kind == "none":
            entry["false_alarm_fraction"] = float(np.mean(alarmed))
        else:
            entry["detected_within_5_percent_fraction"] = float(np.mean(detected))
        out[kind] = entry
    out["targets"] = {
        "scale_median_ratio_unadapted_over_auto_min": 2.0,
        "none_median_ratio_auto_over_exact_max": 1.1,
        "detected_within_5_percent_fraction_min": 0.9,
        "false_alarm_fraction_max": 0.05,
    }
    return out


def replanning(n_repeats: int) -> dict[str, Any]:
    """``OnlineAdapter.avoid`` at D = 3, K = 20, three obstacles appearing mid-way on the remaining path."""
    rng = np.random.RandomState(4)
    z = sp.phase_grid(100)
    base = np.stack([z, np.sin(np.pi * z), 0.5 * z**2], axis=-1)
    demos = base[None] * (1 + 0.1 * rng.normal(size=(20, 1, 3))) + 0.01 * rng.normal(size=(20, 100, 3))
    promp = sp.ProMP(n_basis=20).fit(demos)
    centers = promp.mean(np.array([0.6, 0.75, 0.9]))
    times, clearances = [], []
    for _ in range(n_repeats):
        adapter = sp.OnlineAdapter(promp, drift="auto")
        for zi, yi in zip(z[:50], promp.mean(z[:50])):
            adapter.update(zi, yi)
        start = time.perf_counter()
        replanned = adapter.avoid(centers, 0.05, z_now=z[49])
        times.append(time.perf_counter() - start)
        rest = replanned.mean(z[49] + (1 - z[49]) * sp.phase_grid(200))
        clearances.append(float((np.linalg.norm(rest[:, None] - centers[None], axis=2) - 0.05).min()))
    return {"ms_median": 1e3 * float(np.median(times)), "min_clearance": float(min(clearances)), "target_ms": 10.0}


# ------------------------------------------------------------------ latency
def latency(n_updates: int, n_peer: int) -> dict[str, Any]:
    from movement_primitives.promp import ProMP as PeerProMP

    n_dims, n_basis = 7, 20
    rng = np.random.RandomState(0)
    z = np.linspace(0.0, 1.0, 200)
    Y = np.sin(2 * np.pi * z[None, :, None] * (1 + 0.2 * rng.normal(size=(50, 1, n_dims)))) + 0.01 * rng.normal(size=(50, 200, n_dims))
    promp = sp.ProMP(n_basis=n_basis).fit(Y)
    observations = promp.sample(1, sp.phase_grid(1000), random_state=1)[0]
    phases = np.linspace(0.0, 1.0, 1000)

    def timed_updates(adapter: sp.OnlineAdapter, count: int) -> np.ndarray:
        times = np.empty(count)
        for i in range(count):
            j = i % 1000
            if j == 0:
                adapter.reset()
            start = time.perf_counter_ns()
            adapter.update(phases[j], observations[j])
            times[i] = time.perf_counter_ns() - start
        return times / 1e3

    with threadpool_limits(1):
        progress(f"latency: {n_updates} updates (D=7, K=20)")
        adapter = sp.OnlineAdapter(promp, obs_var=1e-4)
        timed_updates(adapter, 200)  # warm-up
        ours = timed_updates(adapter, n_updates)
        progress("latency: drift='auto' updates")
        auto = timed_updates(sp.OnlineAdapter(promp, obs_var=1e-4, drift="auto"), max(n_updates // 4, 500))
        progress("latency: phase-estimating updates (31 speeds)")
        estimating = sp.OnlineAdapter(promp, obs_var=1e-4, phase_estimation=True)
        est = timed_updates(estimating, max(n_updates // 20, 100))

        progress("latency: movement_primitives condition_position")
        peer = PeerProMP(n_dims=n_dims, n_weights_per_dim=n_basis)
        weights = np.array([peer.weights(z, y) for y in Y])
        peer.from_weight_distribution(weights.mean(axis=0), np.cov(weights, rowvar=False))
        peer_times = np.empty(n_peer)
        batch_times = np.empty(n_peer)
        for i in range(n_peer):
            start = time.perf_counter_ns()
            peer.condition_position(observations[i], y_cov=1e-4 * np.eye(n_dims), t=phases[i])
            peer_times[i] = time.perf_counter_ns() - start
            start = time.perf_counter_ns()
            promp.condition(phases[i], observations[i], var=1e-4)
            batch_times[i] = time.perf_counter_ns() - start
    peer_times /= 1e3
    batch_times /= 1e3
    return {
        "n_dims": n_dims,
        "n_basis": n_basis,
        "n_updates": n_updates,
        "update_us_median": float(np.median(ours)),
        "update_us_p99": float(np.percentile(ours, 99)),
        "update_us_p99_9": float(np.percentile(ours, 99.9)),
        "drift_auto_update_us_median": float(np.median(auto)),
        "drift_auto_update_us_p99": float(np.percentile(auto, 99)),
        "phase_estimation_update_us_median": float(np.median(est)),
        "phase_estimation_update_us_p99": float(np.percentile(est, 99)),
        "peer_movement_primitives_condition_position_us_median": float(np.median(peer_times)),
        "peer_movement_primitives_condition_position_us_p99": float(np.percentile(peer_times, 99)),
        "ratio_peer_over_ours_median": float(np.median(peer_times) / np.median(ours)),
        "segpromp_promp_condition_one_point_us_median": float(np.median(batch_times)),
        "targets": {"median_us": 100.0, "p99_us": 1000.0},
    }


# ------------------------------------------------------------------ obstacle avoidance
def avoidance_model() -> sp.ProMP:
    rng = np.random.RandomState(1)
    z = np.linspace(0.0, 1.0, 100)
    x = z[None] + 0.05 * rng.normal(size=(20, 1))
    y = (0.4 + 0.1 * rng.normal(size=(20, 1))) * np.sin(np.pi * z[None])
    return sp.ProMP(n_basis=20).fit(np.stack([x, y], axis=-1) + 0.01 * rng.normal(size=(20, 100, 2)))


def slsqp_avoidance(promp: sp.ProMP, centers: np.ndarray, radii: np.ndarray, phases: np.ndarray) -> tuple[np.ndarray, float]:
    """The same problem for SciPy's SLSQP: min (w-μ)ᵀΣ⁻¹(w-μ) s.t. every distance ≥ radius."""
    from scipy.optimize import minimize

    n_basis = promp.n_basis
    n_sub = 2 * n_basis
    phi = promp.basis_(phases)
    mu = promp.weight_mean_
    sigma_sub = promp.weight_cov_[:n_sub, :n_sub]
    precision = np.linalg.inv(sigma_sub)
    mu_sub = mu[:n_sub]

    def objective(w: np.ndarray) -> tuple[float, np.ndarray]:
        d = w - mu_sub
        return float(d @ precision @ d), 2 * precision @ d

    def constraint(w: np.ndarray) -> np.ndarray:
        p = phi @ w.reshape(2, n_basis).T
        return (np.sum((p[:, None] - centers[None]) ** 2, axis=2) - radii**2).ravel()

    def jacobian(w: np.ndarray) -> np.ndarray:
        p = phi @ w.reshape(2, n_basis).T
        diff = 2 * (p[:, None] - centers[None])  # (T, M, 2)
        jac = diff[:, :, :, None] * phi[:, None, None, :]  # (T, M, 2, K)
        return jac.reshape(-1, n_sub)

    result = minimize(objective, mu_sub, jac=True, method="SLSQP",
                      constraints=[{"type": "ineq", "fun": constraint, "jac": jacobian}], options={"maxiter": 200})
    shift = result.x - mu_sub
    w = mu + promp.weight_cov_[:, :n_sub] @ np.linalg.solve(sigma_sub, shift)
    return w, float(np.sqrt(shift @ precision @ shift))


def avoidance(repeat: int) -> dict[str, Any]:
    promp = avoidance_model()
    centers = np.array([[0.25, 0.3], [0.5, 0.42], [0.8, 0.2]])
    radii = np.array([0.06, 0.08, 0.06])
    phases = np.linspace(0.0, 1.0, 200)
    progress("avoidance: segpromp")
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        adapted, info = sp.avoid_obstacles(promp, centers, radii, z=phases, return_info=True)
        times.append(time.perf_counter() - start)
    progress("avoidance: SLSQP on the same problem")
    peer_times = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for _ in range(max(repeat // 5, 1)):
            start = time.perf_counter()
            w_peer, peer_mahalanobis = slsqp_avoidance(promp, centers, radii, phases)
            peer_times.append(time.perf_counter() - start)
    peer_clear = promp.with_distribution(w_peer, promp.weight_cov_).mean(phases)
    peer_clearance = float((np.linalg.norm(peer_clear[:, None] - centers[None], axis=2) - radii).min())
    original = promp.mean(phases)
    return {
        "n_basis": 20,
        "n_obstacles": len(radii),
        "n_phases_checked": phases.size,
        "original_min_clearance": float((np.linalg.norm(original[:, None] - centers[None], axis=2) - radii).min()),
        "ms_median": 1e3 * float(np.median(times)),
        "ms_max": 1e3 * float(np.max(times)),
        "iterations": info["iterations"],
        "min_clearance": info["min_clearance"],
        "mahalanobis": info["mahalanobis"],
        "peer_scipy_slsqp_ms_median": 1e3 * float(np.median(peer_times)),
        "peer_scipy_slsqp_mahalanobis": peer_mahalanobis,
        "peer_scipy_slsqp_min_clearance": peer_clearance,
        "ratio_peer_over_ours_time": float(np.median(peer_times) / np.median(times)),
        "target_ms": 50.0,
    }


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="smaller problems and fewer repeats")
    parser.add_argument("--out", type=Path, help="also write the JSON here")
    args = parser.parse_args(argv)
    result = {
        "benchmark": "context_adapt",
        "context": context(25, 40) if args.quick else context(40, 100),
        "disturbance": disturbance(6 if args.quick else 20),
        "drift": drift(6 if args.quick else 20),
        "replanning": replanning(5 if args.quick else 25),
        "latency": latency(3000, 200) if args.quick else latency(20000, 1000),
        "avoidance": avoidance(5 if args.quick else 25),
    }
    return emit(result, args.out)


if __name__ == "__main__":
    main()
