"""The paper's experiment end to end, next to the project's pipeline (``segpromp demo``).

1. generate a paper trajectory (Algorithm 2);
2. the paper's baseline: one 10-basis ProMP over the whole trajectory (Algorithm 1 basis,
   Moore-Penrose pseudoinverse) and the peaks + KMeans segmentation (Algorithm 3);
3. the project: spectral segmentation (eq. 2) and a primitive library (one ProMP per state,
   bases chosen by BIC, boundaries refined);
4. beyond the paper: a ProMP learned from seven real LASA demonstrations, conditioned on
   a start and a via-point (needs ``segpromp[data]``; skipped with a note otherwise);
5. errors, segmentation scores and run times into ``report.json``, the figures as PNG.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from . import io, plotting
from ._progress import Stages
from .basis import paper_basis
from .datasets.synthetic import paper_trajectory
from .exceptions import DataFileError
from .library import PrimitiveLibrary
from .promp import ProMP
from .segmentation import PeakKMeansSegmenter, SpectralSegmenter
from .segmentation.metrics import covering, f1_score

__all__ = ["run_paper_experiment", "format_table", "segment_band"]


def segment_band(library: PrimitiveLibrary, y: np.ndarray) -> np.ndarray:
    """Per-step predictive standard deviation of the library's reconstruction of ``y`` ``(T, D)``.

    Each segment's state ProMP is conditioned on that segment's samples (observation
    variance = the primitive's noise); the band is the posterior predictive with noise, eq. (4).
    """
    std = np.empty_like(y, dtype=float)
    for inst in library.instances_:
        model = library.primitives_[inst.state]
        steps = inst.stop - inst.start
        z = np.linspace(0.0, 1.0, steps)
        posterior = model.condition(z, y[inst.start : inst.stop], var=np.tile(model.noise_var_, (steps, 1)))
        std[inst.start : inst.stop] = np.sqrt(posterior.var(z, noise=True))
    return std


def lasa_conditioning(shape: str = "GShape") -> tuple[dict[str, Any], Any]:
    """Learn a ProMP from the LASA ``shape`` demonstrations and condition it on a new start and a via-point.

    Returns the summary and the figure.
    """
    from .datasets import load_lasa

    demos, times = load_lasa(shape)
    start = time.perf_counter()
    prior = ProMP(n_basis=20).fit(demos, t=times)
    spread = np.sqrt(prior.var(np.array([0.0, 0.5])))
    via_z = np.array([0.0, 0.5])
    via_y = prior.mean(via_z) + np.array([[2.0, -2.0], [-2.0, 2.0]]) * spread  # 2σ away from the demonstrations
    posterior = prior.condition(via_z, via_y, var=0.0)
    seconds = time.perf_counter() - start
    reached = float(np.abs(posterior.mean(via_z) - via_y).max())
    summary = {
        "data": f"LASA {shape}: {len(demos)} demonstrations of {demos[0].shape[0]} steps, 2-D",
        "model": "ProMP, 20 bases per dimension, full weight covariance",
        "via_points": {"z": via_z.tolist(), "y": via_y.tolist()},
        "max_error_at_via_points": reached,
        "posterior_std_at_via_points": np.sqrt(posterior.var(via_z)).tolist(),
        "seconds": seconds,
    }
    figure = plotting.plot_conditioning(prior, posterior, demos, [np.linspace(0, 1, len(d)) for d in demos], via_z, via_y, names=["x [mm]", "y [mm]"])
    figure.suptitle(f"Beyond the paper: ProMP from {len(demos)} real LASA '{shape}' demonstrations, conditioned on a new start and via-point", fontsize=10)
    figure.tight_layout()
    return summary, figure


def grating_skill(seed: int = 0, verbose: bool = True) -> tuple[dict[str, Any], Any]:
    """A skill learned from 11 KUKA grating demonstrations (labels unused), run from the 12th demo's start.

    ``verbose`` shows the segmenter's training progress. Raises
    :class:`~segpromp.exceptions.DataFileError` when the grating data are not installed.
    """
    from .batch import learn_skill
    from .datasets.real import load_grating

    data = load_grating()
    train, held_out = data.demos[1:], data.demos[0]
    start = time.perf_counter()
    skill = learn_skill(train, None, {"seed": seed, "quaternion_dims": (3, 4, 5, 6), "verbose": verbose})
    seconds = time.perf_counter() - start
    run = skill.generate(start=held_out[0])
    summary = {
        "data": f"KUKA carrot grating: {len(train)} demonstrations (xyz + quaternion), the 12th held out",
        "phases": [f"state {s} ({kind})" for s, kind in zip(skill.phase_order_.order, skill.kinds_)],
        "start_error_m": float(np.linalg.norm(run.trajectory[0, :3] - held_out[0, :3])),
        "fit_seconds": seconds,
    }
    figure = plotting.plot_skill_rollout(
        [d[:, :3] for d in train], run, title="Beyond the paper: a grating skill from 11 unlabeled demos, generated from a new start"
    )
    return summary, figure


def grating_execution(out: Path) -> dict[str, Any]:
    """The first grating demonstration on a simulated iiwa, a 5 cm sphere on the mean reach path; writes ``execute.gif``.

    ``plan_around`` is tried first; where it cannot clear the arm it says why, and the
    demonstration is executed as recorded, its collision reported and shown.
    """
    from .datasets.real import load_grating
    from .exceptions import InfeasibleError
    from .robot import SimulatedArm, plan_around

    data = load_grating()
    center = np.mean([d[lab == 1][np.count_nonzero(lab == 1) // 2, :3] for d, lab in zip(data.demos, data.labels)], axis=0)
    demo = data.demos[0]
    summary: dict[str, Any] = {"robot": "kuka_iiwa", "obstacle": {"center": center.tolist(), "radius": 0.05}, "margin": 0.02}
    with SimulatedArm("kuka_iiwa") as arm:
        arm.add_obstacle(center, 0.05)
        start = time.perf_counter()
        try:
            execution = plan_around(arm, demo, margin=0.02)
            summary["plan_around"] = "cleared"
        except InfeasibleError as exc:
            summary["plan_around"] = f"infeasible: {exc}"
            execution = arm.execute(demo)
        summary["seconds"] = time.perf_counter() - start
        summary["execution"] = execution.summary()
        summary["animation"] = str(execution.render(out / "execute.gif", every=60))
    return summary


def _scores(true_cps: np.ndarray, cps: np.ndarray, n: int) -> dict[str, float]:
    return {"covering": covering(true_cps, cps, n), "f1": f1_score(true_cps, cps, n)}


def run_paper_experiment(out_dir: str | Path = "results/demo", seed: int = 0, verbose: bool = True) -> dict[str, Any]:
    """Run the experiment, write ``report.json`` and the figures to ``out_dir``; returns the report."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stages = Stages(7, "segpromp demo", enabled=verbose)

    stages.step(f"generating the paper trajectory (seed {seed})")
    t, y, truth = paper_trajectory(random_state=seed)
    n = len(y)

    stages.step("paper baseline: 10-basis ProMP (pinv) and peaks + KMeans")
    start = time.perf_counter()
    phi = paper_basis(t, n_basis=10)
    baseline_rec = phi @ (np.linalg.pinv(phi) @ y)
    baseline_std = np.full(n, np.std(y - baseline_rec))
    baseline_fit_s = time.perf_counter() - start
    start = time.perf_counter()
    peaks = PeakKMeansSegmenter(n_clusters=3, random_state=seed).fit(y)
    peaks_s = time.perf_counter() - start

    stages.step("segpromp: spectral segmentation (eq. 2) and the primitive library (one ProMP per state)")
    start = time.perf_counter()
    library = PrimitiveLibrary(segmenter=SpectralSegmenter(random_state=seed), random_state=seed).fit(y)
    library_s = time.perf_counter() - start
    spectral = library.segmenter_
    ours_rec = library.reconstruct()
    ours_std = segment_band(library, y[:, None])[:, 0]

    stages.step("beyond the paper: conditioning a ProMP learned from real LASA demonstrations")
    try:
        lasa_summary, lasa_figure = lasa_conditioning()
    except ImportError as exc:
        lasa_summary, lasa_figure = {"skipped": str(exc)}, None

    stages.step("beyond the paper: a skill of phase primitives learned from the unlabeled grating demonstrations")
    try:
        skill_summary, skill_figure = grating_skill(seed, verbose)
    except (ImportError, DataFileError) as exc:
        skill_summary, skill_figure = {"skipped": str(exc)}, None

    stages.step("beyond the paper: a grating demonstration on a simulated iiwa, an obstacle on its reach path")
    try:
        execution_summary = grating_execution(out)
    except (ImportError, DataFileError) as exc:
        execution_summary = {"skipped": str(exc)}

    stages.step(f"writing the report and figures to {out}")
    mse = lambda a, b: float(np.mean((a - b) ** 2))  # noqa: E731
    report = {
        "experiment": "paper trajectory (Algorithm 2): sin(t), t in [0, 4π], 1000 points, noise 0.1, 5 obstacles",
        "seed": seed,
        "true_change_points": truth.change_points.tolist(),
        "methods": {
            "paper baseline": {
                "reconstruction": "one ProMP, 10 Algorithm-1 bases over the whole trajectory, pinv weights",
                "segmentation": "find_peaks(|y|, height=std(y)) + KMeans(3) (Algorithm 3)",
                "mse_vs_noisy": mse(baseline_rec, y),
                "mse_vs_clean": mse(baseline_rec, truth.clean),
                **_scores(truth.change_points, peaks.change_points_, n),
                "change_points": peaks.change_points_.tolist(),
                "seconds": baseline_fit_s + peaks_s,
            },
            "segpromp": {
                "reconstruction": "primitive library: one ProMP per state, bases by BIC " + json.dumps(library.n_basis_),
                "segmentation": "SpectralSegmenter (eq. 2 on sliding-window features), boundaries refined by fit error",
                "mse_vs_noisy": mse(ours_rec, y),
                "mse_vs_clean": mse(ours_rec, truth.clean),
                **_scores(truth.change_points, library.change_points_, n),
                "segmenter_only": _scores(truth.change_points, spectral.change_points_, n),
                "change_points": library.change_points_.tolist(),
                "n_states": len(library.primitives_),
                "seconds": library_s,
            },
        },
    }
    figures = {
        "fig1_disturbances.png": plotting.plot_disturbances(t, y, truth),
        "fig2_segmentation.png": plotting.plot_paper_segmentation(
            t, y, peaks.peaks_, peaks.peak_labels_, peaks.change_points_,
            library.change_points_, library.labels_, truth.change_points,
        ),
        "fig3_reconstruction.png": plotting.plot_reconstruction(
            t, y, ours_rec, ours_std, clean=truth.clean,
            title="Fig. 3 — original vs reconstructed (segpromp primitive library, ±2σ predictive band)",
        ),
        "fig3_baseline_reconstruction.png": plotting.plot_reconstruction(
            t, y, baseline_rec, baseline_std, clean=truth.clean,
            title="Fig. 3 (paper baseline) — single 10-basis ProMP, ±2σ residual band",
        ),
        "comparison.png": plotting.plot_reconstruction_comparison(
            t, truth.clean, {"paper baseline (10 bases)": baseline_rec, "segpromp library": ours_rec}
        ),
    }
    report["beyond_the_paper"] = {"lasa_conditioning": lasa_summary, "grating_skill": skill_summary, "grating_execution": execution_summary}
    if lasa_figure is not None:
        figures["lasa_conditioning.png"] = lasa_figure
    if skill_figure is not None:
        figures["grating_skill.png"] = skill_figure
    report["figures"] = [str(plotting.save_figure(fig, out / name)) for name, fig in figures.items()]
    io.write_text(out / "report.json", json.dumps(report, indent=2))
    stages.close()
    return report


def format_table(report: dict[str, Any]) -> str:
    """The report's methods as a fixed-width table."""
    columns = ["mse_vs_noisy", "mse_vs_clean", "covering", "f1", "seconds"]
    lines = [f"{'method':<16}" + "".join(f"{c:>14}" for c in columns)]
    for name, row in report["methods"].items():
        lines.append(f"{name:<16}" + "".join(f"{row[c]:>14.4f}" for c in columns))
    return "\n".join(lines)
