"""The grating demonstrations on simulated arms: tracking, and whole-arm avoidance with plan_around.

Usage: ``python benchmarks/robot.py [--quick] [--out FILE]``

For each robot (KUKA iiwa, Franka Panda; base at the origin; pybullet, headless):

- all 12 grating demonstrations replayed with the kinematic and the position controller
  (100 Hz): median tracking error over every step, joint-limit and joint-velocity
  violations, microseconds per step;
- a sphere of radius 5 cm on the mean path of the reach phase (the middle sample of each
  demo's reach, averaged), margin 2 cm, on demo 0: the execution without ``plan_around``
  (its collision and links), then ``plan_around``: the end effector's smallest clearance, the
  smallest clearance of any link, ok, and the seconds for planning and checking the
  3 000-step execution.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import emit  # noqa: E402

import segpromp as sp  # noqa: E402
from segpromp.datasets.real import load_grating  # noqa: E402
from segpromp.robot import SimulatedArm, plan_around  # noqa: E402

RADIUS, MARGIN = 0.05, 0.02


def replay(model: str, demos: list[np.ndarray]) -> dict:
    out = {}
    with SimulatedArm(model) as arm:
        for controller in ("kinematic", "position"):
            errors, limits, speeds, steps, seconds = [], 0, 0, 0, 0.0
            for demo in demos:
                start = time.perf_counter()
                execution = arm.execute(demo, controller=controller)
                seconds += time.perf_counter() - start
                errors.append(execution.tracking_error)
                limits += int(execution.limit_violation.sum())
                speeds += int(execution.velocity_violation.sum())
                steps += len(demo)
            out[controller] = {
                "median_tracking_error_m": float(np.median(np.concatenate(errors))),
                "p99_tracking_error_m": float(np.percentile(np.concatenate(errors), 99)),
                "joint_limit_violations": limits,
                "joint_velocity_violations": speeds,
                "microseconds_per_step": 1e6 * seconds / steps,
            }
    out["targets"] = {
        "kinematic median <= 2 mm": out["kinematic"]["median_tracking_error_m"] <= 0.002,
        "no joint-limit violation": out["kinematic"]["joint_limit_violations"] == 0,
        "position median <= 10 mm": out["position"]["median_tracking_error_m"] <= 0.010,
    }
    return out


def avoidance(model: str, demo: np.ndarray, center: np.ndarray) -> dict:
    with SimulatedArm(model) as arm:
        arm.add_obstacle(center, RADIUS)
        plain = arm.execute(demo)
        result = {"without_plan_around": {"ok": plain.ok, "reasons": plain.reasons,
                                          "links_in_collision": sorted({plain.closest_link[i] for i in np.flatnonzero(plain.min_clearance < 0)})}}
        start = time.perf_counter()
        try:
            execution = plan_around(arm, demo, margin=MARGIN)
        except sp.InfeasibleError as exc:
            result["plan_around"] = {"infeasible": str(exc), "seconds": time.perf_counter() - start}
            return result
        seconds = time.perf_counter() - start
        end_clear = float(np.min(np.linalg.norm(execution.achieved[:, :3] - center, axis=1)) - RADIUS)
        result["plan_around"] = {
            "ok": execution.ok,
            "end_effector_clearance_m": end_clear,
            "min_link_clearance_m": float(execution.min_clearance.min()),
            "closest_link": execution.closest_link[int(np.argmin(execution.min_clearance))],
            "max_deviation_from_demo_m": float(np.linalg.norm(execution.planned[:, :3] - demo[:, :3], axis=1).max()),
            "seconds": seconds,
            "steps": len(demo),
        }
        result["targets"] = {
            "end effector >= 2 cm": end_clear >= MARGIN - 1e-3,
            "no link penetrates": bool(execution.min_clearance.min() >= 0.0),
            "collision reported without plan_around": not plain.ok and bool(result["without_plan_around"]["links_in_collision"]),
            "plan + check <= 10 s": seconds <= 10.0,
        }
        return result


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="3 demos for the replay")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    data = load_grating()
    demos = data.demos[:3] if args.quick else data.demos
    center = np.mean([d[lab == 1][np.count_nonzero(lab == 1) // 2, :3] for d, lab in zip(data.demos, data.labels)], axis=0)
    result = {"obstacle_center_m": center.tolist(), "radius_m": RADIUS, "margin_m": MARGIN}
    for model in ("kuka_iiwa", "franka_panda"):
        print(f"robot {model}", file=sys.stderr)
        result[model] = {"replay": replay(model, demos), "avoidance": avoidance(model, data.demos[0], center)}
    return emit(result, args.out)


if __name__ == "__main__":
    main()
