"""The command line: success paths, one-line errors with exit status 2, the installed command."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from segpromp import io
from segpromp.cli import main

SCRIPT = Path(sys.executable).parent / "segpromp"


@pytest.fixture()
def recording(tmp_path: Path) -> Path:
    path = tmp_path / "rec.csv"
    assert main(["generate", "--seed", "3", "--out", str(path)]) == 0
    return path


def test_generate_writes_trajectory_and_truth(recording: Path) -> None:
    traj = io.read_trajectory(recording)
    assert traj.y.shape == (1000, 1) and traj.t is not None
    truth = json.loads(recording.with_name(recording.name + ".truth.json").read_text())
    assert len(truth["windows"]) == 5 and len(truth["labels"]) == 1000
    assert all(0 < cp < 1000 for cp in truth["change_points"])


def test_segment_writes_a_consistent_json(recording: Path, tmp_path: Path) -> None:
    out = tmp_path / "seg.json"
    assert main(["segment", str(recording), "--method", "peaks", "--out", str(out)]) == 0
    result = json.loads(out.read_text())
    labels = np.array(result["labels"])
    switches = (np.flatnonzero(np.diff(labels)) + 1).tolist()
    assert switches == result["change_points"]
    assert result["segments"][0][0] == 0 and result["segments"][-1][1] == 1000


def test_learn_then_condition(tmp_path: Path) -> None:
    demos = []
    for i in range(3):
        path = tmp_path / f"demo{i}.csv"
        z = np.linspace(0, 1, 80)
        io.write_trajectory(path, np.column_stack([np.sin(3 * z) + 0.1 * i, z * i]))
        demos.append(str(path))
    model = tmp_path / "model.npz"
    assert main(["learn", *demos, "--n-basis", "8", "--out", str(model)]) == 0
    out = tmp_path / "cond.csv"
    assert main(["condition", str(model), "--via", "0.5:1.0,2.0", "--steps", "11", "--out", str(out)]) == 0
    table = io.read_trajectory(out)
    assert table.columns == ["mean0", "mean1", "std0", "std1"]
    np.testing.assert_allclose(table.y[5, :2], [1.0, 2.0], atol=1e-6)
    assert np.all(table.y[5, 2:] < 1e-6)


def test_condition_prints_csv_to_stdout(tmp_path: Path, capsys) -> None:
    path = tmp_path / "demo.csv"
    io.write_trajectory(path, np.sin(np.linspace(0, 3, 50)))
    model = tmp_path / "m.npz"
    main(["learn", str(path), "--out", str(model)])
    capsys.readouterr()
    assert main(["condition", str(model), "--steps", "4"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0] == "z,mean0,std0" and len(lines) == 5


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["segment", "missing.csv"], "does not exist"),
        (["learn", "missing.csv", "--out", "m.npz"], "does not exist"),
        (["condition", "missing.npz"], "does not exist"),
        (["learn", "x.csv", "--n-basis", "0", "--out", "m.npz"], "at least 1"),
        (["segment", "x.csv", "--method", "magic"], "invalid choice"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_errors_are_one_line_with_status_2(argv: list[str], message: str, capsys) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1 and "Traceback" not in err


def test_malformed_inputs_are_reported(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("x\n1\nabc\n")
    assert main(["segment", str(bad)]) == 2
    assert "non-numeric" in capsys.readouterr().err
    model = tmp_path / "fake.npz"
    model.write_bytes(b"garbage")
    assert main(["condition", str(model), "--via", "0.5:1"]) == 2
    assert "model file" in capsys.readouterr().err
    good = tmp_path / "good.csv"
    io.write_trajectory(good, np.sin(np.linspace(0, 3, 50)))
    main(["learn", str(good), "--out", str(tmp_path / "m.npz")])
    capsys.readouterr()
    assert main(["condition", str(tmp_path / "m.npz"), "--via", "1.5:1"]) == 2
    assert "[0, 1]" in capsys.readouterr().err
    assert main(["condition", str(tmp_path / "m.npz"), "--via", "0.5"]) == 2


def test_installed_command_end_to_end(tmp_path: Path) -> None:
    if not SCRIPT.exists():
        pytest.skip(f"the console script is not installed next to {sys.executable}")
    rec = tmp_path / "r.csv"
    run = lambda *args: subprocess.run([str(SCRIPT), *args], capture_output=True, text=True)  # noqa: E731
    assert run("generate", "--seed", "1", "--out", str(rec)).returncode == 0
    result = run("segment", str(rec), "--method", "peaks")
    assert result.returncode == 0 and "change_points" in json.loads(result.stdout)
    failed = run("segment", str(tmp_path / "nope.csv"))
    assert failed.returncode == 2 and len(failed.stderr.strip().splitlines()) == 1


def test_contextual_model_from_the_command_line(tmp_path: Path, capsys) -> None:
    z = np.linspace(0, 1, 60)
    files, rows = [], ["amplitude"]
    for i, amplitude in enumerate(np.linspace(0.5, 2.0, 8)):
        path = tmp_path / f"demo{i}.csv"
        io.write_trajectory(path, amplitude**2 * np.sin(2 * np.pi * z))
        files.append(str(path))
        rows.append(str(amplitude))
    contexts = tmp_path / "contexts.csv"
    contexts.write_text("\n".join(rows) + "\n")
    model = tmp_path / "ctx.npz"
    assert main(["learn", *files, "--contexts", str(contexts), "--n-basis", "8", "--out", str(model)]) == 0
    capsys.readouterr()
    assert main(["condition", str(model), "--context", "1.2", "--steps", "5"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    peak = float(lines[2].split(",")[1])  # z = 0.25, where sin(2πz) = 1
    assert peak == pytest.approx(1.44, abs=0.05)
    assert main(["condition", str(model), "--steps", "5"]) == 2
    assert "--context" in capsys.readouterr().err
    bad_rows = tmp_path / "short.csv"
    bad_rows.write_text("amplitude\n1.0\n")
    assert main(["learn", *files, "--contexts", str(bad_rows), "--out", str(model)]) == 2


def test_adapt_writes_figure_and_summary(tmp_path: Path, capsys) -> None:
    # the GIF path is covered (more cheaply) in test_adapt.py
    out = tmp_path / "adapt"
    assert main(["adapt", "--out", str(out), "--quiet"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["improvement"] >= 2.0
    assert (out / "adapt.png").read_bytes().startswith(b"\x89PNG")


def test_segment_with_the_deep_method_reports_its_criterion(recording: Path, tmp_path: Path) -> None:
    pytest.importorskip("torch", reason="torch (extra segpromp[deep]) is not installed")
    out = tmp_path / "seg.json"
    assert main(["segment", str(recording), "--method", "deep", "--seed", "0", "--out", str(out)]) == 0
    result = json.loads(out.read_text())
    criterion = result["criterion"]
    assert criterion["window"] >= 8 and criterion["min_duration"] == criterion["window"]
    assert criterion["change_point_cost_nats"] > 0
    assert all(0 < c < result["n_steps"] for c in result["change_points"])


def test_plot_reports_the_file_it_wrote_and_repeated_exact_via_points_are_accepted(recording: Path, tmp_path: Path, capsys) -> None:
    assert main(["plot", "recording", str(recording), "--out", str(tmp_path / "pnoext")]) == 0
    assert (tmp_path / "pnoext.png").is_file() and not (tmp_path / "pnoext").exists()
    assert capsys.readouterr().err.strip() == f"wrote {tmp_path / 'pnoext.png'}"
    demo = io.write_trajectory(tmp_path / "d.csv", np.column_stack([np.linspace(0, 1, 30)]))
    model = tmp_path / "m.npz"
    assert main(["learn", str(demo), str(demo), "--n-basis", "5", "--out", str(model)]) == 0
    assert main(["condition", str(model), "--via", "0.5:1", "--via", "0.5:1", "--steps", "3"]) == 0
    assert capsys.readouterr().out.splitlines()[2].split(",")[1] == "1"
