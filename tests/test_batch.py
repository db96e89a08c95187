"""Batch runs on Dask: one result per input, a manifest, failures alone, resumable after a kill."""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed", reason="dask.distributed (extra segpromp[batch]) is not installed")

import segpromp as sp  # noqa: E402
from segpromp.batch import expand_inputs, run_batch, segment_file  # noqa: E402

SETTINGS = {"method": "spectral", "n_states": None, "seed": 0, "topic": None, "fields": None}
SCRIPT = Path(sys.executable).parent / "segpromp"


def _inputs(folder: Path, n: int, n_steps: int = 2000) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i in range(n):
        y, _ = sp.datasets.synthetic_task(n_steps, 4, 3, n_states=3, random_state=i)
        paths.append(sp.io.write_trajectory(folder / f"rec{i:02d}.csv", y))
    return paths


def _results(out: Path) -> dict[str, dict]:
    lines = [json.loads(line) for line in (out / "manifest.jsonl").read_text().splitlines()]
    return {entry["input"]: json.loads((out / entry["output"]).read_text()) for entry in lines if entry["status"] == "done"}


def test_every_input_is_segmented_as_alone_and_a_bad_one_fails_alone(tmp_path: Path) -> None:
    paths = _inputs(tmp_path / "in", 5)
    (tmp_path / "in" / "broken.csv").write_text("x\nnot a number\n2\n3\n")
    summary = run_batch("segment", [tmp_path / "in"], tmp_path / "out", SETTINGS, workers=2, verbose=False)
    assert summary == {**summary, "inputs": 6, "done": 5, "skipped": 0, "failed": 1}
    manifest = [json.loads(line) for line in (tmp_path / "out" / "manifest.jsonl").read_text().splitlines()]
    assert len(manifest) == 6 and {entry["input"] for entry in manifest} == {str(p) for p in [*paths, tmp_path / "in" / "broken.csv"]}
    failed = [entry for entry in manifest if entry["status"] == "failed"]
    assert len(failed) == 1 and "non-numeric value" in failed[0]["error"] and failed[0]["output"] is None
    for path, result in _results(tmp_path / "out").items():
        assert result == segment_file(path, SETTINGS)  # what `segpromp segment` gives for it alone


def test_a_rerun_skips_what_is_done_and_redoes_what_changed(tmp_path: Path) -> None:
    paths = _inputs(tmp_path / "in", 3)
    run_batch("segment", [str(tmp_path / "in" / "*.csv")], tmp_path / "out", SETTINGS, workers=1, verbose=False)
    again = run_batch("segment", [str(tmp_path / "in" / "*.csv")], tmp_path / "out", SETTINGS, workers=1, verbose=False)
    assert (again["done"], again["skipped"]) == (0, 3)
    y, _ = sp.datasets.synthetic_task(2000, 4, 3, n_states=3, random_state=99)
    sp.io.write_trajectory(paths[0], y)  # new content: redone
    changed = run_batch("segment", [str(tmp_path / "in" / "*.csv")], tmp_path / "out", SETTINGS, workers=1, verbose=False)
    assert (changed["done"], changed["skipped"]) == (1, 2)
    other = run_batch("segment", [tmp_path / "in"], tmp_path / "out", {**SETTINGS, "method": "peaks"}, workers=1, verbose=False)
    assert other["done"] == 3  # other settings: everything redone
    assert len((tmp_path / "out" / "manifest.jsonl").read_text().splitlines()) == 3


def test_a_batch_killed_midway_completes_on_a_rerun_with_nothing_lost_or_doubled(tmp_path: Path) -> None:
    _inputs(tmp_path / "in", 24, n_steps=4000)
    clean = tmp_path / "clean"
    run_batch("segment", [tmp_path / "in"], clean, SETTINGS, workers=2, verbose=False)
    out = tmp_path / "out"
    command = [str(SCRIPT), "batch", "segment", str(tmp_path / "in"), "--out", str(out), "--workers", "2", "--quiet"]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 120
    manifest = out / "manifest.jsonl"
    while time.time() < deadline and (not manifest.is_file() or len(manifest.read_text().splitlines()) < 4):
        time.sleep(0.05)
    import os

    os.killpg(process.pid, signal.SIGKILL)  # the command and its workers, at once
    process.wait()
    partial = len(manifest.read_text().splitlines()) if manifest.is_file() else 0
    assert partial < 24, "the batch finished before it could be killed"
    assert subprocess.run(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode == 0
    lines = [json.loads(line) for line in manifest.read_text().splitlines()]
    assert len(lines) == 24 and all(entry["status"] == "done" for entry in lines) and len({e["input"] for e in lines}) == 24
    assert _results(out) == _results(clean)
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".")) == []  # no temporary files left
    assert len(list(out.glob("*.json"))) == 24


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_existing_scheduler_with_a_separate_worker_process(tmp_path: Path) -> None:
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", str(port), "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                               "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        from distributed import Client

        with Client(address, timeout=60) as client:
            client.wait_for_workers(1, timeout=60)
        paths = _inputs(tmp_path / "in", 3)
        summary = run_batch("segment", [tmp_path / "in"], tmp_path / "out", SETTINGS, scheduler=address, verbose=False)
        assert summary["done"] == 3
        for path, result in _results(tmp_path / "out").items():
            assert result["change_points"] == segment_file(path, SETTINGS)["change_points"]
        assert {str(p) for p in paths} == set(_results(tmp_path / "out"))
    finally:
        worker.terminate()
        scheduler.terminate()
        worker.wait(timeout=30)
        scheduler.wait(timeout=30)


def test_inputs_are_files_folders_and_globs_once_each(tmp_path: Path) -> None:
    paths = _inputs(tmp_path / "in" / "sub", 2)
    found = expand_inputs([tmp_path / "in", str(tmp_path / "in" / "sub" / "*.csv"), paths[0]])
    assert found == sorted(paths)
    with pytest.raises(sp.ValidationError, match="matches no file"):
        expand_inputs([str(tmp_path / "nothing*.csv")])
    assert np.all([p.is_file() for p in found])


def test_batch_learn_makes_one_model_per_folder_of_demonstrations(tmp_path: Path) -> None:
    z = np.linspace(0.0, 1.0, 60)
    for task, shift in (("reach", 0.0), ("wipe", 1.0)):
        for i in range(3):
            sp.io.write_trajectory(tmp_path / "tasks" / task / f"demo{i}.csv", np.sin(2 * np.pi * z + shift + 0.1 * i)[:, None])
    mixed = tmp_path / "tasks" / "mixed"
    sp.io.write_trajectory(mixed / "a.csv", np.ones((20, 1)), t=np.arange(20.0))
    sp.io.write_trajectory(mixed / "b.csv", np.ones((20, 1)))
    summary = run_batch("learn", [str(tmp_path / "tasks" / "*")], tmp_path / "out", {"n_basis": 8}, workers=1, verbose=False)
    assert (summary["done"], summary["failed"]) == (2, 1)
    lines = {Path(e["input"]).name: e for e in map(json.loads, (tmp_path / "out" / "manifest.jsonl").read_text().splitlines())}
    assert "time column" in lines["mixed"]["error"]
    reach = sp.ProMP.load(tmp_path / "out" / lines["reach"]["output"])
    alone = sp.ProMP(n_basis=8).fit([sp.io.read_trajectory(p).y for p in sorted((tmp_path / "tasks" / "reach").iterdir())])
    np.testing.assert_array_equal(reach.weight_mean_, alone.weight_mean_)


def test_batch_skill_makes_one_skill_per_folder(tmp_path: Path) -> None:
    rng = np.random.RandomState(0)
    for task in ("a", "b"):
        for i in range(3):
            s = np.linspace(0.0, 1.0, 150)[:, None]
            reach = np.hstack([s, 0.5 * s]) + rng.normal(0, 1e-3, (150, 2))
            hold = np.tile(reach[-1], (150, 1)) + rng.normal(0, 1e-3, (150, 2))
            sp.io.write_trajectory(tmp_path / "tasks" / task / f"demo{i}.csv", np.vstack([reach, hold]))
    settings = {"method": "spectral", "seed": 0, "quaternion_dims": None}
    summary = run_batch("skill", [str(tmp_path / "tasks" / "*")], tmp_path / "out", settings, workers=1, verbose=False)
    assert (summary["done"], summary["failed"]) == (2, 0)
    entry = json.loads((tmp_path / "out" / "manifest.jsonl").read_text().splitlines()[0])
    skill = sp.Skill.load(tmp_path / "out" / entry["output"])
    demos = [sp.io.read_trajectory(p).y for p in sorted(Path(entry["input"]).iterdir())]
    alone = sp.Skill(segmenter=sp.SpectralSegmenter(random_state=0), random_state=0).fit(demos)
    np.testing.assert_array_equal(skill.generate(start=demos[0][0]).trajectory, alone.generate(start=demos[0][0]).trajectory)
