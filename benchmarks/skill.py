"""Skill against one whole-trajectory ProMP: leave-one-out generalisation from a new start.

Usage: ``python benchmarks/skill.py [--quick] [--structure auto|phases|whole] [--structure-rule test|lower_median] [--out FILE]``

``--structure-rule lower_median`` replaces the library's choice in ``structure="auto"`` (the
phases only where a one-sided Wilcoxon test finds their inner leave-one-out errors lower) by
the rule it replaced, the structure with the lower median inner error: an ablation.

Grating (12 KUKA demos, pose = xyz + quaternion): for each held-out demo, a ``Skill`` (default
segmenter, labels never used) and one whole-trajectory ProMP (30 bases, the 7 columns as
given) are fitted on the other 11 and conditioned on the held-out demo's first pose. The error
is the DTW position error against the held-out demo: the mean distance (m) between the xyz
positions matched by the DTW warping path (``dtaidistance``, squared Euclidean cost). The
oracle is the same ``Skill`` with the true phase labels as its segmentation. Also reported:

- the oscillation amplitude of the generated grating phase (the phase whose instances overlap
  the true grating label most) against the demonstrations' median, as the norm of the
  per-axis std of xyz minus its 101-step moving average;
- continuity: the largest step of the rollout over the demonstrations' 99th-percentile step;
- ``fit`` seconds on 11 demos.

EPFL 3-D sets (``3D_viapoint_*``, ``3D_Cshape_*``, positions only, no labels): the same
leave-one-out comparison of ``Skill`` and a whole-trajectory ProMP (30 bases): the ratio of the
median errors, of the mean errors, the folds where the Skill is better, and a one-sided paired
Wilcoxon test of "the Skill's errors are larger".
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from dtaidistance import dtw_ndim
from scipy.ndimage import uniform_filter1d
from scipy.stats import wilcoxon

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import emit  # noqa: E402

import segpromp as sp  # noqa: E402
from segpromp.datasets.real import epfl3d_names, load_epfl3d, load_grating  # noqa: E402
from segpromp.segmentation.base import BaseSegmenter  # noqa: E402

GRATE = 2  # the grating label of the KUKA demos


class GivenLabels(BaseSegmenter):
    """The oracle: returns the labels it was given, one array per recording, in order."""

    def __init__(self, labels=None):
        self.labels = labels

    def _fit_labels(self, recordings):
        return [np.asarray(lab) for lab in self.labels]


def dtw_error(a: np.ndarray, b: np.ndarray) -> float:
    """Mean distance between the points the DTW warping path matches."""
    path = np.array(dtw_ndim.warping_path(np.ascontiguousarray(a), np.ascontiguousarray(b), use_c=True))
    return float(np.mean(np.linalg.norm(a[path[:, 0]] - b[path[:, 1]], axis=1)))


def amplitude(xyz: np.ndarray) -> float:
    return float(np.linalg.norm((xyz - uniform_filter1d(xyz, 101, axis=0, mode="nearest")).std(axis=0)))


def whole_promp(train: list[np.ndarray], start: np.ndarray, n_basis: int = 30) -> np.ndarray:
    model = sp.ProMP(n_basis=n_basis).fit(train).condition(0.0, start)
    return model.mean(sp.phase_grid(int(round(np.mean([len(d) for d in train])))))


def grating_phase(skill: sp.Skill, labels: list[np.ndarray]) -> int:
    """The phase whose instances hold the most steps with the true grating label."""
    overlap = [sum(np.count_nonzero(labels[d][a:b] == GRATE) for d, a, b in members) for members in skill.instances_]
    return int(np.argmax(overlap))


def grating(folds: list[int], structure: str = "auto") -> dict:
    data = load_grating()
    demos, labels = data.demos, data.labels
    p99 = float(np.percentile(np.concatenate([np.linalg.norm(np.diff(d[:, :3], axis=0), axis=1) for d in demos]), 99))
    demo_amp = float(np.median([amplitude(d[lab == GRATE, :3]) for d, lab in zip(demos, labels)]))
    rows = []
    for held in folds:
        train = [d for i, d in enumerate(demos) if i != held]
        train_labels = [lab for i, lab in enumerate(labels) if i != held]
        target = demos[held]
        row = {"fold": held, "whole_promp": dtw_error(whole_promp(train, target[0])[:, :3], target[:, :3])}
        for name, segmenter in (("skill", None), ("oracle", GivenLabels(train_labels))):
            start = time.perf_counter()
            skill = sp.Skill(segmenter=segmenter, quaternion_dims=(3, 4, 5, 6), structure=structure, random_state=0).fit(train)
            seconds = time.perf_counter() - start
            run = skill.generate(start=target[0])
            phase = grating_phase(skill, train_labels)
            steps = np.linalg.norm(np.diff(run.trajectory[:, :3], axis=0), axis=1)
            row[name] = dtw_error(run.trajectory[:, :3], target[:, :3])
            row[f"{name}_fit_seconds"] = seconds
            row[f"{name}_kinds"] = skill.kinds_
            row[f"{name}_grating_amplitude"] = amplitude(run.trajectory[run.phases == phase, :3])
            row[f"{name}_max_step_over_p99"] = float(steps.max() / p99)
            row[f"{name}_start_error_m"] = float(np.linalg.norm(run.trajectory[0, :3] - target[0, :3]))
        rows.append(row)
        print(f"grating fold {held}: whole {row['whole_promp']:.4f} skill {row['skill']:.4f} oracle {row['oracle']:.4f}", file=sys.stderr)
    whole = np.array([r["whole_promp"] for r in rows])
    summary = {
        "median_whole_promp_m": float(np.median(whole)),
        "median_skill_m": float(np.median([r["skill"] for r in rows])),
        "median_oracle_m": float(np.median([r["oracle"] for r in rows])),
        "demo_grating_amplitude_m": demo_amp,
        "p99_demo_step_m": p99,
    }
    for name in ("skill", "oracle"):
        summary[f"ratio_{name}_to_whole"] = summary[f"median_{name}_m"] / summary["median_whole_promp_m"]
        amps = np.array([r[f"{name}_grating_amplitude"] for r in rows])
        summary[f"{name}_amplitude_ratio_median"] = float(np.median(amps) / demo_amp)
        summary[f"{name}_amplitude_ratio_range"] = [float(amps.min() / demo_amp), float(amps.max() / demo_amp)]
        summary[f"{name}_max_step_over_p99"] = float(max(r[f"{name}_max_step_over_p99"] for r in rows))
        summary[f"{name}_fit_seconds_max"] = float(max(r[f"{name}_fit_seconds"] for r in rows))
    summary["targets"] = {
        "ratio_skill_to_whole <= 0.6": summary["ratio_skill_to_whole"] <= 0.6,
        "amplitude within 30%": abs(summary["skill_amplitude_ratio_median"] - 1.0) <= 0.3,
        "max step <= 5 x p99": summary["skill_max_step_over_p99"] <= 5.0,
        "fit <= 60 s": summary["skill_fit_seconds_max"] <= 60.0,
    }
    return {"summary": summary, "folds": rows}


def epfl(max_folds: int | None, structure: str = "auto") -> dict:
    sets = {}
    for name in epfl3d_names():
        if not (name.startswith("3D_viapoint") or name.startswith("3D_Cshape")):
            continue
        demos = [d[:, :3] for d in load_epfl3d(name)]
        folds = range(len(demos)) if max_folds is None else range(min(max_folds, len(demos)))
        whole, skill_err, kinds, rows = [], [], [], []
        for held in folds:
            train = [d for i, d in enumerate(demos) if i != held]
            target = demos[held]
            whole.append(dtw_error(whole_promp(train, target[0]), target))
            skill = sp.Skill(structure=structure, random_state=0).fit(train)
            skill_err.append(dtw_error(skill.generate(start=target[0]).trajectory, target))
            kinds.append(len(skill.kinds_))
            rows.append({"fold": held, "whole_promp": whole[-1], "skill": skill_err[-1], "structure": skill.structure_,
                         "structure_errors": skill.structure_errors_})
        sets[name] = {
            "folds": len(whole),
            "median_whole_promp_m": float(np.median(whole)),
            "median_skill_m": float(np.median(skill_err)),
            "ratio_skill_to_whole": float(np.median(skill_err) / np.median(whole)),
            "mean_ratio_skill_to_whole": float(np.mean(skill_err) / np.mean(whole)),
            # strictly better: a Skill of one primitive can equal the ProMP up to rounding
            "folds_skill_better": int(np.count_nonzero(np.array(skill_err) < np.array(whole) * (1.0 - 1e-9))),
            # one-sided paired test of "the Skill's error is larger", fold by fold
            "wilcoxon_p_skill_worse": float(wilcoxon(skill_err, whole, alternative="greater").pvalue),
            "phases_per_skill_median": float(np.median(kinds)),
            "per_fold": rows,
        }
        print(f"{name}: {({k: v for k, v in sets[name].items() if k != 'per_fold'})}", file=sys.stderr)
    return {"sets": sets, "no_worse_on_all_sets": all(s["ratio_skill_to_whole"] <= 1.0 for s in sets.values())}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="3 grating folds, 3 folds per EPFL set")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--structure", choices=["auto", "phases", "whole"], default="auto", help="Skill(structure=...) (default auto)")
    parser.add_argument("--structure-rule", choices=["test", "lower_median"], default="test",
                        help="how structure='auto' chooses: the library's test, or the lower median (ablation)")
    args = parser.parse_args(argv)
    if args.structure_rule == "lower_median":
        import segpromp.skill

        # "p-value" 0 exactly where the phases' median inner error is the lower (ties: phases, as the old rule's min)
        segpromp.skill._paired_p_value = lambda phases, whole: 0.0 if np.median(phases) <= np.median(whole) else 1.0
    result = {
        "structure": args.structure,
        "structure_rule": args.structure_rule,
        "grating": grating([0, 4, 8] if args.quick else list(range(12)), args.structure),
        "epfl3d": epfl(3 if args.quick else None, args.structure),
    }
    return emit(result, args.out)


if __name__ == "__main__":
    main()
