"""`import segpromp` stays light: no torch, no matplotlib."""

from __future__ import annotations

import subprocess
import sys

import pytest


def test_import_does_not_pull_torch_or_matplotlib() -> None:
    code = (
        "import sys, segpromp as sp\n"
        "sp.ProMP; sp.datasets.paper_trajectory; sp.PeakKMeansSegmenter\n"
        "heavy = [m for m in ('torch', 'matplotlib') if m in sys.modules]\n"
        "print(','.join(heavy))\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == ""


def test_public_names_resolve() -> None:
    import segpromp as sp

    for name in ("ProMP", "GaussianBasis", "paper_basis", "datasets", "io", "ValidationError"):
        assert getattr(sp, name) is not None
    assert sp.__version__
    with pytest.raises(AttributeError):
        sp.does_not_exist  # noqa: B018
