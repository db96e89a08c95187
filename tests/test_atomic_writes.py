"""Every file segpromp writes appears complete or not at all, and a failure leaves the old file intact."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import segpromp as sp
from segpromp import io
from segpromp.cli import main


def _writers() -> dict[str, tuple[str, Callable[[Path], Any]]]:
    """Each: (file name, write it)."""
    values = np.arange(40.0).reshape(20, 2)
    promp = sp.ProMP(n_basis=4).fit(np.stack([values, values + 1.0]))

    def figure(path: Path) -> Any:
        from segpromp import plotting

        return plotting.save_figure(plotting.plot_promp(promp), path)

    return {
        "csv trajectory": ("traj.csv", lambda path: io.write_trajectory(path, values)),
        "npz trajectory": ("traj.npz", lambda path: io.write_trajectory(path, values)),
        "model": ("model.npz", lambda path: promp.save(path)),
        "text": ("out.json", lambda path: io.write_text(path, '{"a": 1}')),
        "figure": ("figure.png", figure),
    }


class _Interrupted(Exception):
    pass


@pytest.mark.parametrize("writer", sorted(_writers()))
@given(existing=st.booleans(), cut=st.integers(0, 4096))
@settings(max_examples=10, deadline=None)
def test_a_write_that_fails_midway_leaves_the_old_file_and_no_debris(writer: str, existing: bool, cut: int, tmp_path_factory) -> None:
    folder = tmp_path_factory.mktemp("atomic")
    name, write = _writers()[writer]
    target = folder / name
    if existing:
        target.write_bytes(b"the previous result")
    real_replace = os.replace

    def truncate_then_fail(src: Any, dst: Any) -> None:
        with open(src, "rb+") as partial:  # the new content, cut short, as a kill would leave it
            partial.truncate(min(cut, os.path.getsize(src)))
        raise _Interrupted

    os.replace = truncate_then_fail
    try:
        with pytest.raises(_Interrupted):
            write(target)
    finally:
        os.replace = real_replace
    assert sorted(p.name for p in folder.iterdir()) == ([name] if existing else [])
    if existing:
        assert target.read_bytes() == b"the previous result"
    write(target)  # and a write that completes replaces it whole
    assert sorted(p.name for p in folder.iterdir()) == [name]


def test_sigterm_during_condition_keeps_the_existing_output(tmp_path: Path) -> None:
    demo = io.write_trajectory(tmp_path / "demo.csv", np.sin(np.linspace(0, 3, 50))[:, None])
    model = tmp_path / "m.npz"
    assert main(["learn", str(demo), str(demo), "--n-basis", "10", "--out", str(model)]) == 0
    out = tmp_path / "cond.csv"
    assert main(["condition", str(model), "--steps", "5", "--out", str(out)]) == 0
    before = out.read_bytes()
    script = Path(sys.executable).parent / "segpromp"
    for delay in (1.5, 3.0):  # while the 2 000 000 rows are being written
        process = subprocess.Popen([str(script), "condition", str(model), "--steps", "2000000", "--out", str(out)],
                                   stderr=subprocess.DEVNULL)
        time.sleep(delay)
        process.send_signal(signal.SIGTERM)
        process.wait(timeout=60)
        after = out.read_bytes()
        assert after == before or io.read_trajectory(out).y.shape == (2_000_000, 2)  # old or new, never cut
        assert sorted(p.name for p in tmp_path.iterdir()) == ["cond.csv", "demo.csv", "m.npz"]  # no debris


def test_generate_truth_files_are_named_after_the_whole_file(tmp_path: Path) -> None:
    assert main(["generate", "--seed", "1", "--out", str(tmp_path / "g.csv")]) == 0
    assert main(["generate", "--seed", "2", "--out", str(tmp_path / "g.txt")]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.csv", "g.csv.truth.json", "g.txt", "g.txt.truth.json"]
    assert (tmp_path / "g.csv.truth.json").read_text() != (tmp_path / "g.txt.truth.json").read_text()


def test_generate_that_fails_on_the_truth_file_leaves_nothing(tmp_path: Path) -> None:
    (tmp_path / "g.csv.truth.json").mkdir()  # the truth file cannot be written
    assert main(["generate", "--seed", "1", "--out", str(tmp_path / "g.csv")]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.csv.truth.json"]


def test_written_files_get_the_mode_of_a_plain_open_or_keep_the_replaced_ones(tmp_path: Path) -> None:
    import os
    import stat

    from segpromp.io import write_text

    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    new = write_text(tmp_path / "new.txt", "y")
    assert stat.S_IMODE(new.stat().st_mode) == stat.S_IMODE(plain.stat().st_mode)
    os.chmod(new, 0o640)
    write_text(new, "z")
    assert stat.S_IMODE(new.stat().st_mode) == 0o640 and new.read_text() == "z"
