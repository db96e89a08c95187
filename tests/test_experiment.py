"""`segpromp demo`: the paper experiment runs and writes its report and figures."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import segpromp as sp
from segpromp.cli import main
from segpromp.experiment import segment_band


@pytest.fixture(scope="module")
def demo_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("demo")
    assert main(["demo", "--out", str(out), "--seed", "1", "--quiet"]) == 0
    return out


def test_demo_writes_report_and_figures(demo_dir: Path) -> None:
    report = json.loads((demo_dir / "report.json").read_text())
    for name in ("paper baseline", "segpromp"):
        row = report["methods"][name]
        for key in ("mse_vs_noisy", "mse_vs_clean", "covering", "f1", "seconds"):
            assert np.isfinite(row[key])
        assert 0.0 <= row["covering"] <= 1.0 and 0.0 <= row["f1"] <= 1.0
    for figure in ("fig1_disturbances.png", "fig2_segmentation.png", "fig3_reconstruction.png", "comparison.png"):
        data = (demo_dir / figure).read_bytes()
        assert data.startswith(b"\x89PNG") and len(data) > 10_000


def test_demo_baseline_is_the_paper_pinv_fit(demo_dir: Path) -> None:
    report = json.loads((demo_dir / "report.json").read_text())
    t, y, truth = sp.datasets.paper_trajectory(random_state=1)
    phi = sp.paper_basis(t, 10)
    rec = phi @ np.linalg.pinv(phi) @ y
    assert report["methods"]["paper baseline"]["mse_vs_clean"] == pytest.approx(np.mean((rec - truth.clean) ** 2))


def test_demo_goes_beyond_the_paper_on_lasa(demo_dir: Path) -> None:
    lasa = json.loads((demo_dir / "report.json").read_text())["beyond_the_paper"]["lasa_conditioning"]
    if "skipped" in lasa:
        pytest.skip(lasa["skipped"])
    assert lasa["max_error_at_via_points"] < 1e-6
    assert (demo_dir / "lasa_conditioning.png").exists()


def test_segment_band_is_the_conditioned_predictive_std() -> None:
    rng = np.random.default_rng(0)
    y = np.concatenate([np.zeros(100), np.ones(100)]) + rng.normal(0, 0.1, 200)
    lib = sp.PrimitiveLibrary(segmenter=sp.PeakKMeansSegmenter(random_state=0), n_basis=4, refine=False).fit(y)
    std = segment_band(lib, y[:, None])
    assert std.shape == (200, 1) and np.all(std > 0)
    # the band is the noise plus a small weight uncertainty: close to the primitives' noise
    noise = max(model.noise_var_[0] for model in lib.primitives_.values())
    assert np.all(std[:, 0] < 2 * np.sqrt(noise))
