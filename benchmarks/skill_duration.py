"""Which typical phase duration should ``Skill.generate`` use: the log-normal's median or the mean?

``Skill.generate(sample=False)`` gives every phase its typical duration. Two estimators are
defensible: the median of the fitted log-normal, ``exp(mean log d)`` (the library's until this
comparison), and the mean duration of the instances (the convention of a whole-trajectory ProMP,
which is replayed at the demonstrations' mean length; the library's since). The choice is made on the EPFL sets that no issue scores
(``3D_sink``, ``3D-pick-box``, ``3D-cube-pick``): the rule with the lower median, over those
sets, of the leave-one-out ratio ``Skill / whole ProMP`` (``skill.py``'s protocol) is the
better one; a tie keeps the median. The scored sets (``3D_viapoint_*``, ``3D_Cshape_*``) are
reported beside them, in the same run, and did not decide.

Usage: ``python benchmarks/skill_duration.py [--quick] [--out FILE.json]``
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import emit  # noqa: E402
from skill import dtw_error, whole_promp  # noqa: E402

import segpromp as sp  # noqa: E402
import segpromp.skill  # noqa: E402
from segpromp.datasets.real import epfl3d_names, load_epfl3d  # noqa: E402

UNSCORED = ("3D_sink", "3D-pick-box", "3D-cube-pick")
RULES = {"median": lambda d: float(np.exp(d.log_mean)), "mean": lambda d: float(np.mean(d.seconds))}


def _fold(args: tuple[str, int, str]) -> dict[str, Any]:
    name, held, rule = args
    segpromp.skill.Duration.typical = property(RULES[rule])  # this worker's rule
    demos = [d[:, :3] for d in load_epfl3d(name)]
    train, target = [d for i, d in enumerate(demos) if i != held], demos[held]
    skill = sp.Skill(random_state=0).fit(train)
    return {"set": name, "fold": held, "rule": rule, "whole_promp": dtw_error(whole_promp(train, target[0]), target),
            "skill": dtw_error(skill.generate(start=target[0]).trajectory, target), "structure": skill.structure_}


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="3 folds per set")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    names = [n for n in epfl3d_names() if n in UNSCORED or n.startswith(("3D_viapoint", "3D_Cshape"))]
    jobs = [(n, held, rule) for n in names for held in range(3 if args.quick else len(load_epfl3d(n))) for rule in RULES]
    with ProcessPoolExecutor(2) as pool:
        rows = list(pool.map(_fold, jobs))
    sets: dict[str, Any] = {}
    for name in names:
        entry: dict[str, Any] = {"scored_by_issue_15": name not in UNSCORED}
        for rule in RULES:
            mine = [r for r in rows if r["set"] == name and r["rule"] == rule]
            entry[f"ratio_{rule}"] = float(np.median([r["skill"] for r in mine]) / np.median([r["whole_promp"] for r in mine]))
        sets[name] = entry
        print(f"{name}: {entry}", file=sys.stderr)
    deciding = {rule: float(np.median([sets[n][f"ratio_{rule}"] for n in UNSCORED if n in sets])) for rule in RULES}
    chosen = "mean" if deciding["mean"] < deciding["median"] else "median"
    return emit({"quick": args.quick, "deciding_median_ratio": deciding, "chosen": chosen, "sets": sets, "folds": rows}, args.out)


if __name__ == "__main__":
    main()
