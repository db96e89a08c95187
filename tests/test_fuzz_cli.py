"""Every subcommand on generated malformed files: exit status 2, one line on stderr, no file left behind."""

from __future__ import annotations

import contextlib
import io as text_io
import json
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from segpromp import io
from segpromp.cli import main

# --------------------------------------------------------------- malformed files
# Each builder writes a file that no command can accept and returns its path.


def _binary(folder: Path, draw: Any, suffix: str) -> Path:
    # 0xff never occurs in UTF-8 and NUL never in a CSV or JSON text
    path = folder / f"blob{suffix}"
    path.write_bytes(draw(st.sampled_from([b"\xff", b"\x00"])) + draw(st.binary(max_size=64)))
    return path


def _bad_csv(folder: Path, draw: Any, suffix: str = ".csv") -> Path:
    n_rows, n_cols = draw(st.integers(2, 6)), draw(st.integers(1, 3))
    rows = [[repr(float(v)) for v in row] for row in np.arange(n_rows * n_cols).reshape(n_rows, n_cols)]
    row, col = draw(st.integers(0, n_rows - 1)), draw(st.integers(0, n_cols - 1))
    defect = draw(st.sampled_from(["text", "empty", "nan", "ragged", "header only", "no header", "times back"]))
    header = ["t", *(f"y{d}" for d in range(n_cols - 1))] if defect == "times back" and n_cols > 1 else [f"y{d}" for d in range(n_cols)]
    if defect == "text":
        rows[row][col] = draw(st.sampled_from(["abc", "1,5", "--", "0x1g"])).replace(",", ";")
    elif defect == "empty":  # one empty cell; with one column that is a blank line, which is skipped
        rows[row][col] = "" if n_cols > 1 else "?"
    elif defect == "nan":
        rows[row][col] = draw(st.sampled_from(["nan", "inf", "-inf"]))
    elif defect == "ragged":
        rows[row] = rows[row] + ["1.0"]
    elif defect == "header only":
        rows = []
    elif defect == "times back":
        if n_cols == 1:
            rows = []
        else:
            for r in rows:
                r[0] = "0.0"
    lines = ([] if defect == "no header" else [",".join(header)]) + [",".join(r) for r in rows]
    if defect == "no header":
        lines = [",".join(["1.0"] * n_cols)] + lines
    path = folder / f"bad{suffix}"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _bad_npz(folder: Path, draw: Any, suffix: str = ".npz") -> Path:
    path = folder / f"bad{suffix}"
    defect = draw(st.sampled_from(["zip junk", "no y", "complex", "nan", "3-D", "objects", "times"]))
    y = np.linspace(0.0, 1.0, 20).reshape(10, 2)
    with open(path, "wb") as handle:
        if defect == "zip junk":
            handle.write(b"PK\x03\x04" + draw(st.binary(max_size=64)))
        elif defect == "no y":
            np.savez(handle, x=y)
        elif defect == "complex":
            np.savez(handle, y=y + 1j)
        elif defect == "nan":
            np.savez(handle, y=np.where(y > 0.5, np.nan, y))
        elif defect == "3-D":
            np.savez(handle, y=y[None])
        elif defect == "objects":
            np.savez(handle, y=np.array([{"a": 1}], dtype=object))
        else:
            np.savez(handle, y=y, t=np.zeros(10))
    return path


def _bad_npy(folder: Path, draw: Any) -> Path:
    path = folder / "bad.npy"
    defect = draw(st.sampled_from(["junk", "complex", "3-D", "objects", "empty"]))
    if defect == "junk":
        path.write_bytes(b"\x93NUMPY" + draw(st.binary(max_size=32)))
        return path
    value = {
        "complex": np.ones((10, 2)) * 1j,
        "3-D": np.ones((2, 10, 2)),
        "objects": np.array([None, 1], dtype=object),
        "empty": np.zeros((0, 2)),
    }[defect]
    np.save(path, value, allow_pickle=defect == "objects")
    return path


def _bad_trajectory(folder: Path, draw: Any) -> Path:
    kind = draw(st.sampled_from(["binary", "csv", "npz", "npy", "directory"]))
    if kind == "binary":
        return _binary(folder, draw, ".csv")
    if kind == "csv":
        return _bad_csv(folder, draw)
    if kind == "npz":
        return _bad_npz(folder, draw)
    if kind == "npy":
        return _bad_npy(folder, draw)
    path = folder / "a_folder.csv"
    path.mkdir()
    return path


def _bad_model(folder: Path, draw: Any) -> Path:
    kind = draw(st.sampled_from(["binary", "trajectory", "header", "arrays", "npy"]))
    path = folder / "model.npz"
    if kind == "binary":
        return _binary(folder, draw, ".npz")
    if kind == "npy":
        path = folder / "model.npy"
        np.save(path, np.zeros(3))
        return path
    if kind == "trajectory":
        io.write_trajectory(path, np.zeros((5, 1)))
        return path
    t = np.linspace(0.0, 1.0, 30)
    model_file = folder / "good.npz"
    from segpromp import ProMP

    ProMP(n_basis=4).fit(np.stack([np.sin(t + p)[:, None] for p in range(3)])).save(model_file)
    with np.load(model_file, allow_pickle=False) as archive:
        arrays = {name: archive[name] for name in archive.files}
    model_file.unlink()
    header = json.loads(str(arrays["__segpromp_header__"]))
    if kind == "header":
        header.update(draw(st.sampled_from([{"params": [1, 2]}, {"version": 99}, {"class": "Nope"}, {"format": "x"}])))
        arrays["__segpromp_header__"] = np.array(json.dumps(header))
    else:
        name = draw(st.sampled_from(["weight_cov", "noise_var", "weight_mean"]))
        arrays[name] = -np.abs(arrays[name]) - 1.0 if name != "weight_mean" else arrays[name][:-1]
    with open(path, "wb") as handle:
        np.savez(handle, **arrays)
    return path


def _bad_json(folder: Path, draw: Any, n_steps: int, with_labels: bool) -> Path:
    """A segmentation (``with_labels``) or ground-truth JSON no command can use."""
    path = folder / "seg.json"
    label_defects = [json.dumps({"change_points": [3], "labels": [0, 1]}), json.dumps({"change_points": [3], "labels": "zero"})]
    content = draw(
        st.sampled_from(
            label_defects * with_labels
            + [
                "{not json",
                "[1, 2, 3]",
                json.dumps({"change_points": [0]}),
                json.dumps({"change_points": [n_steps]}),
                json.dumps({"change_points": [5.5]}),
                json.dumps({"change_points": ["a"]}),
                json.dumps({"change_points": [7, 3]}),
            ]
        )
    )
    path.write_text(content)
    return path


def _good_recording(folder: Path) -> Path:
    return io.write_trajectory(folder / "good.csv", np.sin(np.linspace(0, 6, 40))[:, None])


# ------------------------------------------------------------------ commands
# Each returns the argv for one subcommand given malformed input in `folder`, and the
# paths the command would write (which must not exist afterwards).

Command = Callable[[Path, Any], tuple[list[str], list[Path]]]


def _segment(folder: Path, draw: Any) -> tuple[list[str], list[Path]]:
    method = draw(st.sampled_from(["peaks", "spectral", "deep"]))
    out = folder / "out" / "seg.json"
    return ["segment", str(_bad_trajectory(folder, draw)), "--method", method, "--out", str(out)], [out]


def _learn(folder: Path, draw: Any) -> tuple[list[str], list[Path]]:
    out = folder / "out" / "model.npz"
    good = io.write_trajectory(folder / "good.npz", np.ones((30, 1)) * np.linspace(0, 1, 30)[:, None])
    if draw(st.booleans()):
        files = [str(good), str(_bad_trajectory(folder, draw))]
        return ["learn", *files, "--n-basis", "5", "--out", str(out)], [out]
    if draw(st.booleans()):  # a time column in one file but not the other
        timed = io.write_trajectory(folder / "timed.csv", np.ones((30, 1)), t=np.arange(30.0))
        return ["learn", str(good), str(timed), "--out", str(out)], [out]
    contexts = _binary(folder, draw, ".csv") if draw(st.booleans()) else _bad_csv(folder, draw, ".ctx.csv")
    return ["learn", str(good), str(good), "--contexts", str(contexts), "--out", str(out)], [out]


def _condition(folder: Path, draw: Any) -> tuple[list[str], list[Path]]:
    out = folder / "out" / "cond.csv"
    return ["condition", str(_bad_model(folder, draw)), "--via", "0.5:1", "--out", str(out)], [out]


def _plot(folder: Path, draw: Any) -> tuple[list[str], list[Path]]:
    out = folder / "out" / "figure.png"
    choice = draw(st.sampled_from(["recording", "model", "segmentation", "truth", "extension"]))
    if choice == "recording":
        return ["plot", "recording", str(_bad_trajectory(folder, draw)), "--out", str(out)], [out]
    if choice == "model":
        return ["plot", "model", str(_bad_model(folder, draw)), "--out", str(out)], [out]
    if choice == "extension":
        bad_out = folder / "out" / draw(st.sampled_from(["figure.xyz", "figure.png.bak", "figure.docx"]))
        return ["plot", "recording", str(_good_recording(folder)), "--out", str(bad_out)], [bad_out, bad_out.with_suffix(".png")]
    flag = "--segmentation" if choice == "segmentation" else "--truth"
    return ["plot", "recording", str(_good_recording(folder)), flag, str(_bad_json(folder, draw, 40, flag == "--segmentation")), "--out", str(out)], [out]


def _adapt(folder: Path, draw: Any) -> tuple[list[str], list[Path]]:
    out = folder / "out"
    if draw(st.booleans()):
        return ["adapt", str(_bad_model(folder, draw)), "--out", str(out), "--quiet"], [out]
    animation = folder / "anim" / draw(st.sampled_from(["a.xyz", "a.png", "a"]))
    return ["adapt", "--out", str(out), "--animate", str(animation), "--quiet"], [out, animation]


def _demo(folder: Path, draw: Any) -> tuple[list[str], list[Path]]:
    blocker = folder / "taken"
    blocker.write_text("a file where the output folder should go")
    return ["demo", "--out", str(blocker / "demo"), "--quiet"], [blocker / "demo"]


def _generate(folder: Path, draw: Any) -> tuple[list[str], list[Path]]:
    out = folder / "out" / "traj.csv"
    option = draw(st.sampled_from([["--num-points", "1"], ["--num-obstacles", "-1"], ["--noise", "nan"], ["--noise", "-1"]]))
    return ["generate", "--out", str(out), *option], [out, out.with_name(out.name + ".truth.json")]


def _batch(folder: Path, draw: Any) -> tuple[list[str], list[Path]]:
    out = folder / "out"
    inputs = draw(st.sampled_from([[str(folder / "none*.csv")], [str(folder / "empty_folder")]]))
    (folder / "empty_folder").mkdir()
    return ["batch", "segment", *inputs, "--out", str(out), "--quiet"], [out]


def _skill(folder: Path, draw: Any) -> tuple[list[str], list[Path]]:
    out = folder / "out" / "skill.npz"
    if draw(st.booleans()):
        good = io.write_trajectory(folder / "good.csv", np.column_stack([np.linspace(0, 1, 60)] * 2))
        return ["skill", "learn", str(good), str(_bad_trajectory(folder, draw)), "--method", "spectral", "--out", str(out)], [out]
    run = folder / "out" / "run.csv"
    if draw(st.booleans()):
        return ["skill", "generate", str(_bad_model(folder, draw)), "--out", str(run)], [run]
    figure = folder / "out" / "skill.png"
    return ["plot", "skill", str(_bad_model(folder, draw)), "--out", str(figure)], [figure]


def _execute(folder: Path, draw: Any) -> tuple[list[str], list[Path]]:
    pytest.importorskip("pybullet")
    out = folder / "out" / "exec.json"
    choice = draw(st.sampled_from(["trajectory", "obstacle", "animation"]))
    if choice == "trajectory":
        return ["execute", str(_bad_trajectory(folder, draw)), "--out", str(out)], [out]
    good = io.write_trajectory(folder / "path.csv", np.column_stack([np.full(20, 0.45), np.linspace(-0.2, 0.2, 20), np.full(20, 0.5)]))
    if choice == "obstacle":
        obstacle = draw(st.sampled_from(["1,2,3", "0,0,0,-1", "a,b,c,d"]))
        return ["execute", str(good), f"--obstacle={obstacle}", "--out", str(out)], [out]
    animation = folder / "anim" / draw(st.sampled_from(["a.xyz", "a.png", "a"]))
    return ["execute", str(good), "--animate", str(animation), "--out", str(out)], [out, animation]


COMMANDS: dict[str, Command] = {
    "skill": _skill,
    "execute": _execute,
    "batch": _batch,
    "segment": _segment,
    "learn": _learn,
    "condition": _condition,
    "plot": _plot,
    "adapt": _adapt,
    "demo": _demo,
    "generate": _generate,
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
@given(data=st.data())
@settings(max_examples=25, deadline=None)
def test_malformed_input_gives_status_2_one_line_and_no_file(command: str, data: st.DataObject) -> None:
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        argv, outputs = COMMANDS[command](folder, data.draw)
        stderr, stdout = text_io.StringIO(), text_io.StringIO()
        with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(stdout):
            status = main(argv)
        lines = [line for line in stderr.getvalue().splitlines() if line.strip()]
        assert status == 2, (argv, stderr.getvalue())
        assert len(lines) == 1 and "Traceback" not in stderr.getvalue(), stderr.getvalue()
        assert lines[0].startswith(("error:", "segpromp: error:")), lines[0]
        for path in outputs:
            assert not path.exists(), f"{path} left behind by {argv}"


@given(data=st.data())
@settings(max_examples=60, deadline=None)
def test_every_malformed_trajectory_is_refused_by_the_reader(data: st.DataObject) -> None:
    """Guards the builders: one that wrote a readable file would make the test above vacuous."""
    from segpromp.exceptions import DataFileError

    with tempfile.TemporaryDirectory() as name:
        path = _bad_trajectory(Path(name), data.draw)
        with pytest.raises(DataFileError):
            trajectory = io.read_trajectory(path)
            raise AssertionError(f"{path.name} was read: {trajectory.y.shape}")
