"""Run every benchmark (``make bench``) and write one JSON file per benchmark plus a summary.

Usage: ``python benchmarks/run_all.py [--quick] [--out DIR] [--only NAME ...]``
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
# name -> script; each script has main(argv) that prints its JSON and returns it as a dict
BENCHMARKS = {
    "promp": "promp.py",
    "library": "library.py",
    "segmentation_paper": "segmentation_paper.py",
    "segmentation": "segmentation.py",
    "segmentation_boundaries": "segmentation_boundaries.py",
    "segmentation_short_demos": "segmentation_short_demos.py",
    "segmentation_positions": "segmentation_positions.py",
    "period_background": "period_background.py",
    "context_adapt": "context_adapt.py",
    "bags": "bags.py",
    "batch": "batch.py",
    "skill": "skill.py",
    "skill_duration": "skill_duration.py",
    "robot": "robot.py",
}


def _load(name: str, filename: str):
    spec = importlib.util.spec_from_file_location(f"bench_{name}", HERE / filename)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="smaller settings in every benchmark")
    parser.add_argument("--out", type=Path, default=Path("results/bench"))
    parser.add_argument("--only", nargs="*", choices=sorted(BENCHMARKS), help="run only these")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    summary = {}
    for name, filename in BENCHMARKS.items():
        if args.only and name not in args.only:
            continue
        print(f"=== benchmark {name} ===", file=sys.stderr, flush=True)
        start = time.perf_counter()
        module = _load(name, filename)
        extra = ["--quick"] if args.quick else []
        module.main([*extra, "--out", str(args.out / f"{name}.json")])
        summary[name] = {"seconds": time.perf_counter() - start, "file": str(args.out / f"{name}.json")}
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
