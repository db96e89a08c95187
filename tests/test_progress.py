"""Progress display: a live bar on a terminal, a few plain lines in a log, nothing when quiet."""

from __future__ import annotations

import io

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from segpromp._progress import Stages, progress


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@given(total=st.integers(1, 5000))
@settings(max_examples=15, deadline=None)
def test_a_log_gets_at_most_one_line_per_tenth_and_no_carriage_return(total: int) -> None:
    log = io.StringIO()
    bar = progress(total, "work", stream=log)
    for _ in range(total):
        bar.update()
    bar.close()
    lines = log.getvalue().splitlines()
    assert "\r" not in log.getvalue()
    assert 1 <= len(lines) <= 12  # the first display, one per 10 %, the last
    assert lines[-1].startswith("work") and f"{total}/{total}" in lines[-1]


@pytest.mark.parametrize("stream", [io.StringIO(), _Terminal()])
def test_quiet_means_nothing(stream: io.StringIO) -> None:
    bar = progress(100, "work", enabled=False, stream=stream)
    for _ in range(100):
        bar.update()
    bar.close()
    assert stream.getvalue() == ""


def test_a_terminal_gets_a_live_bar() -> None:
    terminal = _Terminal()
    bar = progress(10, "work", stream=terminal)
    for _ in range(10):
        bar.update()
    bar.close()
    assert "\r" in terminal.getvalue() and "10/10" in terminal.getvalue()


def test_stages_count_each_stage_once(capsys: pytest.CaptureFixture[str]) -> None:
    stages = Stages(3, "job")
    for name in ("one", "two", "three"):
        stages.step(name)
    stages.close()
    err = capsys.readouterr().err
    assert "3/3" in err.splitlines()[-1] and "three" in err and "\r" not in err
