"""The ``segpromp`` command: a thin argparse layer over the public API.

Every error (missing or malformed file, bad option value) exits with status 2 and one
line on stderr; no traceback.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import SegprompError

__all__ = ["main"]


class UsageError(Exception):
    """A command-line usage error (reported in one line, exit status 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line instead of usage + message
        raise UsageError(f"{self.prog}: {message}")


def _via(text: str) -> tuple[float, list[float]]:
    """Parse ``Z:Y[,Y...]``."""
    try:
        phase, values = text.split(":", 1)
        return float(phase), [float(v) for v in values.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--via must look like Z:Y[,Y...] (e.g. 0.5:1.0,2.0), got {text!r}") from None


def _floats(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None


def _ints(text: str) -> list[int]:
    try:
        return [int(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}") from None


def _at_least(minimum: int) -> Any:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be at least {minimum}, got {value}")
        return value

    return parse


def _write_json(data: dict[str, Any], out: Path | None) -> None:
    from .io import write_text

    text = json.dumps(data, indent=2)
    if out is None:
        print(text)
    else:
        write_text(out, text + "\n")
        print(f"wrote {out}", file=sys.stderr)


# ---------------------------------------------------------------------------- commands
def _cmd_demo(args: argparse.Namespace) -> int:
    from .experiment import format_table, run_paper_experiment

    report = run_paper_experiment(args.out, seed=args.seed, verbose=not args.quiet)
    print(format_table(report))
    print(f"\nreport and figures written to {args.out}")
    return 0


def _cmd_generate(args: argparse.Namespace) -> int:
    from .datasets import paper_trajectory
    from .io import atomic_path, write_text, write_trajectory

    t, y, truth = paper_trajectory(args.num_points, args.num_obstacles, args.noise, random_state=args.seed)
    truth_path = truth_file(args.out)
    content = {
        "change_points": truth.change_points.tolist(),
        "windows": [list(w) for w in truth.windows],
        "labels": truth.labels.tolist(),
        "clean": truth.clean.tolist(),
    }
    # both files complete, or neither: the trajectory is renamed into place after the truth file
    with atomic_path(args.out) as trajectory:
        write_trajectory(trajectory, y, t=t, columns=["y"])
        write_text(truth_path, json.dumps(content))
    print(f"wrote {args.out} and {truth_path}", file=sys.stderr)
    return 0


def _add_bag_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--topic", default=None, help="topic to read when a file is a ROS bag (.bag, ROS 2 folder, .mcap)")
    parser.add_argument("--fields", type=lambda text: text.split(","), default=None, metavar="F[,F...]",
                        help="bag fields: position,velocity,effort for JointState; columns (e.g. x,y,z) for poses")


def truth_file(path: Path) -> Path:
    """The ground truth written next to a generated trajectory: its full name + ``.truth.json``,
    so that ``g.csv`` and ``g.npz`` never share (and overwrite) one truth file."""
    return path.with_name(path.name + ".truth.json")


def _cmd_segment(args: argparse.Namespace) -> int:
    from .batch import segment_file

    settings = {"method": args.method, "n_states": args.n_states, "seed": args.seed, "topic": args.topic,
                "fields": args.fields, "verbose": True}
    _write_json(segment_file(str(args.file), settings), args.out)
    return 0


def _cmd_learn(args: argparse.Namespace) -> int:
    from .io import read_demonstrations, read_table
    from .promp import ProMP

    demos, times = read_demonstrations(args.files, args.topic, args.fields)
    if args.contexts is None:
        model = ProMP(n_basis=args.n_basis).fit(demos, t=times)
        kind = "a ProMP"
    else:
        from .context import ContextualProMP

        _, contexts = read_table(args.contexts)
        if contexts.shape[0] != len(demos):
            raise UsageError(f"segpromp learn: --contexts has {contexts.shape[0]} row(s) for {len(demos)} demonstration file(s)")
        model = ContextualProMP(n_basis=args.n_basis, method=args.method).fit(demos, contexts, t=times)
        kind = f"a contextual ProMP ({args.method}, {contexts.shape[1]} context variable(s))"
    model.save(args.out)
    print(f"learned {kind} from {len(demos)} demonstration(s); wrote {args.out}", file=sys.stderr)
    return 0


def _load_promp(path: Path, context: list[float] | None) -> Any:
    """A ProMP from a model file; a contextual model file needs ``context`` and gives its prediction."""
    from .io import model_class
    from .promp import ProMP

    if model_class(path) == "ContextualProMP":
        from .context import ContextualProMP

        if context is None:
            raise UsageError(f"segpromp: {path} is a contextual model: give --context C[,C...]")
        return ContextualProMP.load(path).predict(context)
    if context is not None:
        raise UsageError(f"segpromp: {path} is not a contextual model: --context does not apply")
    return ProMP.load(path)


def _cmd_condition(args: argparse.Namespace) -> int:
    from .io import write_trajectory

    model = _load_promp(args.model, args.context)
    for phase, values in args.via:
        model = model.condition(phase, values, var=args.var)
    z = np.linspace(0.0, 1.0, args.steps)
    mean, std = model.mean(z), np.sqrt(model.var(z, noise=args.noise))
    names = [f"mean{d}" for d in range(model.n_dims_)] + [f"std{d}" for d in range(model.n_dims_)]
    if args.out is None:
        print(",".join(["z", *names]))
        for row in np.column_stack([z, mean, std]):
            print(",".join(f"{v:.10g}" for v in row))
    else:
        write_trajectory(args.out, np.column_stack([mean, std]), t=z, columns=names)
        print(f"wrote {args.out}", file=sys.stderr)
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from . import plotting

    out = plotting.figure_path(args.out)
    if args.kind == "model":
        model = _load_promp(args.path, args.context)
        fig = plotting.plot_promp(model, n_samples=args.samples, random_state=0)
    elif args.kind == "skill":
        from .skill import Skill

        fig = plotting.plot_skill(Skill.load(args.path))
    else:
        from .io import read_recording

        recording = read_recording(args.path, args.topic, args.fields)
        change_points, labels, truth = [], None, None
        if args.segmentation is not None:
            segmentation = _read_json(args.segmentation)
            change_points, labels = segmentation.get("change_points", []), segmentation.get("labels")
        if args.truth is not None:
            truth = _read_json(args.truth).get("change_points")
        fig = plotting.plot_segmentation(recording.y, change_points, labels=labels, true_change_points=truth, t=recording.t)
    print(f"wrote {plotting.save_figure(fig, out)}", file=sys.stderr)
    return 0


def _cmd_adapt(args: argparse.Namespace) -> int:
    from .adapt_demo import run_adapt_demo

    summary = run_adapt_demo(args.model, out_dir=args.out, animate=args.animate, random_state=args.seed, verbose=not args.quiet)
    _write_json(summary, None)
    return 0


def _cmd_batch(args: argparse.Namespace) -> int:
    from .batch import run_batch

    if args.task == "learn":
        settings = {"n_basis": args.n_basis, "topic": args.topic, "fields": args.fields}
    elif args.task == "skill":
        if args.method not in ("deep", "spectral"):
            raise UsageError(f"segpromp batch skill: --method must be deep or spectral, got {args.method}")
        settings = {"method": args.method, "seed": args.seed, "quaternion_dims": args.quaternion_dims,
                    "topic": args.topic, "fields": args.fields}
    else:
        settings = {"method": args.method, "n_states": args.n_states, "seed": args.seed, "topic": args.topic, "fields": args.fields}
    summary = run_batch(args.task, args.inputs, args.out, settings, workers=args.workers, scheduler=args.scheduler,
                        verbose=not args.quiet)
    _write_json(summary, None)
    if summary["failed"]:
        raise UsageError(f"segpromp batch: {summary['failed']} of {summary['inputs']} input(s) failed; "
                         f"their reasons are in {summary['manifest']}")
    return 0


def _cmd_skill_learn(args: argparse.Namespace) -> int:
    from .batch import learn_skill
    from .io import read_demonstrations, read_table

    demos, times = read_demonstrations(args.files, args.topic, args.fields)
    contexts = None
    if args.contexts is not None:
        _, contexts = read_table(args.contexts)
        if contexts.shape[0] != len(demos):
            raise UsageError(f"segpromp skill learn: --contexts has {contexts.shape[0]} row(s) for {len(demos)} demonstration file(s)")
    settings = {"method": args.method, "seed": args.seed, "quaternion_dims": args.quaternion_dims, "quaternion_order": args.quaternion_order,
                "structure": args.structure, "verbose": True}
    skill = learn_skill(demos, times, settings, contexts)
    skill.save(args.out)
    print(skill.phase_order_)
    errors = skill.structure_errors_
    measured = (f" (median leave-one-out DTW error: {', '.join(f'{k} {v:.3g}' for k, v in errors.items())}; "
                f"phases better: p = {skill.structure_p_value_:.3g})") if errors else ""
    print(f"structure: {skill.structure_}{measured}")
    for phase, (kind, share, duration) in enumerate(zip(skill.kinds_, skill.rhythmic_shares_, skill.durations_)):
        print(f"phase {phase}: {kind} (oscillation share {share:.2f}), {len(duration.steps)} instance(s), "
              f"typical duration {duration.typical:.4g}")
    print(f"learned a skill of {skill.n_phases_} phase(s) from {len(demos)} demonstration(s); wrote {args.out}", file=sys.stderr)
    return 0


def _cmd_skill_generate(args: argparse.Namespace) -> int:
    from .io import write_trajectory
    from .skill import Skill

    skill = Skill.load(args.model)
    if args.seed is not None and not args.sample:
        raise UsageError("segpromp skill generate: --seed applies to --sample only")
    run = skill.generate(start=args.start, goal=args.goal, context=args.context, sample=args.sample, random_state=args.seed)
    write_trajectory(args.out, run.trajectory, t=run.t, columns=[f"y{d}" for d in range(run.trajectory.shape[1])])
    starts = [0, *(np.flatnonzero(np.diff(run.phases)) + 1).tolist()]
    _write_json({"steps": int(run.trajectory.shape[0]), "phases": run.phases[starts].tolist(), "phase_starts": starts,
                 "duration": float(run.t[-1] - run.t[0])}, None)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


def _obstacle(text: str) -> tuple[list[float], float]:
    values = _floats(text)
    if len(values) != 4 or values[3] <= 0:
        raise argparse.ArgumentTypeError(f"--obstacle must be x,y,z,r with r > 0 (m), got {text!r}")
    return values[:3], values[3]


def _cmd_execute(args: argparse.Namespace) -> int:
    from .io import read_recording
    from .robot import SimulatedArm, plan_around

    if args.animate is not None:
        from .plotting import animation_path

        animation_path(args.animate)
    t = None
    if args.path.suffix.lower() == ".npz" and _model_class_or_none(args.path) == "Skill":
        from .skill import Skill

        source = Skill.load(args.path).generate()
        trajectory, t = source.trajectory, None
    else:
        recording = read_recording(args.path, args.topic, args.fields)
        source, trajectory, t = recording.y, recording.y, recording.t
    with SimulatedArm(args.robot) as arm:
        for center, radius in args.obstacle:
            arm.add_obstacle(center, radius)
        if args.avoid:
            execution = plan_around(arm, trajectory, margin=args.margin, quaternion_dims=args.quaternion_dims, controller=args.controller)
        else:
            execution = arm.execute(trajectory, t=t, quaternion_dims=args.quaternion_dims, controller=args.controller)
        summary = execution.summary()
        if args.animate is not None:
            summary["animation"] = str(execution.render(args.animate))
    _write_json(summary, args.out)
    if not execution.ok:
        raise UsageError("segpromp execute: the execution is not ok: " + "; ".join(execution.reasons))
    return 0


def _model_class_or_none(path: Path) -> str | None:
    """The model class of a model file, or None for a trajectory ``.npz``."""
    from .exceptions import ModelFileError
    from .io import model_class

    try:
        return model_class(path)
    except ModelFileError:
        return None


def _read_json(path: Path) -> dict[str, Any]:
    from .exceptions import DataFileError

    if not path.is_file():
        raise DataFileError(f"file {str(path)!r} does not exist")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise DataFileError(f"{str(path)!r} is not valid JSON: {exc}") from exc
    if not isinstance(data, dict):
        raise DataFileError(f"{str(path)!r} must hold a JSON object")
    return data


# ------------------------------------------------------------------------------ parser
def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``segpromp`` command."""
    parser = _Parser(prog="segpromp", description="Unsupervised segmentation and conditional ProMPs for robot motion.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__import__('segpromp').__version__}")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser, metavar="COMMAND")

    demo = commands.add_parser("demo", help="run the paper's experiment next to the segpromp pipeline")
    demo.add_argument("--out", type=Path, default=Path("results/demo"), help="output folder (default results/demo)")
    demo.add_argument("--seed", type=int, default=0, help="random seed of the trajectory (default 0)")
    demo.add_argument("--quiet", action="store_true", help="no progress display")
    demo.set_defaults(run=_cmd_demo)

    generate = commands.add_parser("generate", help="write a paper trajectory (Algorithm 2) and its ground truth")
    generate.add_argument("--out", type=Path, required=True, help="trajectory file (.csv or .npz); the truth goes to FILE.truth.json (e.g. rec.csv.truth.json)")
    generate.add_argument("--seed", type=int, default=None)
    generate.add_argument("--num-points", type=_at_least(2), default=1000)
    generate.add_argument("--num-obstacles", type=_at_least(0), default=5)
    generate.add_argument("--noise", type=float, default=0.1)
    generate.set_defaults(run=_cmd_generate)

    segment = commands.add_parser("segment", help="segment a recording into states")
    segment.add_argument("file", type=Path, help="trajectory file (.csv, .npz, .npy) or ROS bag (with --topic)")
    segment.add_argument("--method", choices=["peaks", "spectral", "deep"], default="spectral")
    segment.add_argument("--n-states", type=_at_least(1), default=None, help="number of states (default: chosen by the method)")
    segment.add_argument("--seed", type=int, default=0)
    segment.add_argument("--out", type=Path, default=None, help="JSON output (default: stdout)")
    _add_bag_options(segment)
    segment.set_defaults(run=_cmd_segment)

    learn = commands.add_parser("learn", help="learn one ProMP from demonstration files")
    learn.add_argument("files", type=Path, nargs="+", help="one trajectory file or ROS bag (with --topic) per demonstration")
    learn.add_argument("--n-basis", type=_at_least(1), default=20)
    learn.add_argument("--contexts", type=Path, default=None, help="CSV with a header and one row of context values per file: learn a contextual ProMP")
    learn.add_argument("--method", choices=["gp", "linear"], default="gp", help="contextual model: GP (eq. 3) or linear-Gaussian")
    learn.add_argument("--out", type=Path, required=True, help="model file (.npz)")
    _add_bag_options(learn)
    learn.set_defaults(run=_cmd_learn)

    condition = commands.add_parser("condition", help="condition a ProMP on via-points; print mean and std")
    condition.add_argument("model", type=Path, help="model file written by `segpromp learn`")
    condition.add_argument("--context", type=_floats, default=None, metavar="C[,C...]", help="context of a contextual model")
    condition.add_argument("--via", type=_via, action="append", default=[], metavar="Z:Y[,Y...]", help="via-point at phase Z (repeatable)")
    condition.add_argument("--var", type=float, default=0.0, help="variance of each via-point (default 0)")
    condition.add_argument("--steps", type=_at_least(2), default=100, help="number of output steps (default 100)")
    condition.add_argument("--noise", action="store_true", help="include the observation noise in the std")
    condition.add_argument("--out", type=Path, default=None, help="CSV output (default: stdout)")
    condition.set_defaults(run=_cmd_condition)

    plot = commands.add_parser("plot", help="plot a recording (optionally with a segmentation), a model or a skill")
    plot.add_argument("kind", choices=["recording", "model", "skill"])
    plot.add_argument("path", type=Path, help="trajectory file, model file or skill file")
    plot.add_argument("--segmentation", type=Path, default=None, help="JSON from `segpromp segment`")
    plot.add_argument("--truth", type=Path, default=None, help="ground-truth JSON (FILE.truth.json from generate)")
    plot.add_argument("--samples", type=_at_least(0), default=5, help="sample trajectories drawn for a model")
    plot.add_argument("--context", type=_floats, default=None, metavar="C[,C...]", help="context of a contextual model")
    plot.add_argument("--out", type=Path, required=True, help="figure file (.png, .pdf, .svg, ...; no suffix: .png)")
    _add_bag_options(plot)
    plot.set_defaults(run=_cmd_plot)

    batch = commands.add_parser("batch", help="run a command on many recordings at once, on Dask")
    batch.add_argument("task", choices=["segment", "learn", "skill"],
                       help="segment each recording, or learn a ProMP (learn) or a Skill (skill) from each folder of demonstrations")
    batch.add_argument("inputs", nargs="+", help="files, folders or glob patterns (learn: one folder per model)")
    batch.add_argument("--n-basis", type=_at_least(1), default=20, help="learn: bases per dimension (default 20)")
    batch.add_argument("--out", type=Path, required=True, help="folder for one result per input and manifest.jsonl")
    batch.add_argument("--method", choices=["peaks", "spectral", "deep"], default="spectral")
    batch.add_argument("--n-states", type=_at_least(1), default=None)
    batch.add_argument("--quaternion-dims", type=_ints, default=None, metavar="I,J,K,L", help="skill: columns holding a unit quaternion")
    batch.add_argument("--seed", type=int, default=0)
    batch.add_argument("--workers", type=_at_least(1), default=2, help="worker processes of the embedded cluster (default 2)")
    batch.add_argument("--scheduler", default=None, metavar="ADDRESS", help="a running Dask scheduler, e.g. tcp://host:8786")
    batch.add_argument("--quiet", action="store_true", help="no progress display")
    _add_bag_options(batch)
    batch.set_defaults(run=_cmd_batch)

    skill = commands.add_parser("skill", help="learn a skill (phases + primitives) from demonstrations, or generate an execution")
    skill_commands = skill.add_subparsers(dest="skill_command", required=True, parser_class=_Parser, metavar="ACTION")
    skill_learn = skill_commands.add_parser("learn", help="segment demonstrations jointly and learn the phase graph and primitives")
    skill_learn.add_argument("files", type=Path, nargs="+", help="one trajectory file or ROS bag (with --topic) per demonstration")
    skill_learn.add_argument("--quaternion-dims", type=_ints, default=None, metavar="I,J,K,L", help="columns holding a unit quaternion")
    skill_learn.add_argument("--quaternion-order", choices=["xyzw", "wxyz"], default="xyzw")
    skill_learn.add_argument("--contexts", type=Path, default=None, help="CSV with a header and one row of context values per file")
    skill_learn.add_argument("--method", choices=["deep", "spectral"], default="deep", help="segmenter (default deep)")
    skill_learn.add_argument("--structure", choices=["auto", "phases", "whole"], default="auto",
                             help="one primitive per phase, one over each whole demonstration, or (auto) whichever predicts left-out demonstrations better")
    skill_learn.add_argument("--seed", type=int, default=0)
    skill_learn.add_argument("--out", type=Path, required=True, help="skill file (.npz)")
    _add_bag_options(skill_learn)
    skill_learn.set_defaults(run=_cmd_skill_learn)
    skill_generate = skill_commands.add_parser("generate", help="generate an execution of a learned skill")
    skill_generate.add_argument("model", type=Path, help="skill file written by `segpromp skill learn`")
    skill_generate.add_argument("--start", type=_floats, default=None, metavar="X[,X...]", help="first pose, one value per column (--start=-0.3,... when the first is negative)")
    skill_generate.add_argument("--goal", type=_floats, default=None, metavar="X[,X...]", help="last pose (one value per column)")
    skill_generate.add_argument("--context", type=_floats, default=None, metavar="C[,C...]", help="context of a skill learned with --contexts")
    skill_generate.add_argument("--sample", action="store_true", help="draw one execution instead of the mean")
    skill_generate.add_argument("--seed", type=int, default=None, help="seed of --sample")
    skill_generate.add_argument("--out", type=Path, required=True, help="trajectory file (.csv or .npz)")
    skill_generate.set_defaults(run=_cmd_skill_generate)

    execute = commands.add_parser("execute", help="run a trajectory or a skill on a simulated arm (pybullet) and check it")
    execute.add_argument("path", type=Path, help="trajectory file (positions first) or skill file (.npz)")
    execute.add_argument("--robot", choices=["kuka_iiwa", "franka_panda"], default="kuka_iiwa")
    execute.add_argument("--obstacle", type=_obstacle, action="append", default=[], metavar="X,Y,Z,R", help="a sphere (repeatable)")
    execute.add_argument("--avoid", action="store_true", help="adapt the motion around the obstacles first (whole arm)")
    execute.add_argument("--margin", type=float, default=0.02, help="clearance kept by --avoid, in m (default 0.02)")
    execute.add_argument("--quaternion-dims", type=_ints, default=None, metavar="I,J,K,L", help="also track this xyzw quaternion")
    execute.add_argument("--controller", choices=["kinematic", "position"], default="kinematic")
    execute.add_argument("--animate", type=Path, default=None, metavar="RUN.gif", help="write an animation")
    execute.add_argument("--out", type=Path, default=None, help="JSON summary (default: stdout)")
    _add_bag_options(execute)
    execute.set_defaults(run=_cmd_execute)

    adapt = commands.add_parser("adapt", help="online adaptation to a disturbed execution, step by step")
    adapt.add_argument("model", type=Path, nargs="?", default=None, help="ProMP model file (default: built-in disturbed paper trajectories)")
    adapt.add_argument("--out", type=Path, default=Path("results/adapt"), help="output folder (default results/adapt)")
    adapt.add_argument("--animate", type=Path, default=None, metavar="OUT.gif", help="also write the animation as a GIF")
    adapt.add_argument("--seed", type=int, default=0)
    adapt.add_argument("--quiet", action="store_true", help="no progress display")
    adapt.set_defaults(run=_cmd_adapt)
    return parser


def _terminated(signum: int, frame: Any) -> None:
    raise SystemExit(128 + signum)  # unwinds, so half-written outputs are removed, never left behind


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminated) if in_main_thread else None
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return args.run(args)
    except UsageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (SegprompError, OSError, ImportError) as exc:
        print(f"segpromp: error: {exc}", file=sys.stderr)
        return 2
    finally:
        if in_main_thread:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
