"""PrimitiveLibrary: segments → one ProMP per state → reconstruction."""

from __future__ import annotations

import numpy as np
import pytest

import segpromp as sp
from segpromp.segmentation.base import BaseSegmenter, change_points_to_labels


class FixedSegmenter(BaseSegmenter):
    """Returns the change points it was given, alternating two states (for tests)."""

    def __init__(self, change_points=None) -> None:
        self.change_points = change_points

    def _fit_labels(self, recordings):
        out = []
        for rec in recordings:
            segments = change_points_to_labels(self.change_points, rec.shape[0])
            out.append(segments % 2)
        return out


def two_state_signal(n: int = 600, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    z = np.linspace(0, 1, 200)
    up, down = np.sin(np.pi * z), 1.0 - 0.5 * np.sin(2 * np.pi * z)  # a jump at each switch
    clean = np.concatenate([up, down, up])[:n]
    return clean + rng.normal(0, 0.05, clean.shape), clean


def test_one_primitive_per_state_from_all_instances() -> None:
    y, clean = two_state_signal()
    lib = sp.PrimitiveLibrary(segmenter=FixedSegmenter([200, 400]), refine=False).fit(y)
    assert sorted(lib.primitives_) == [0, 1]
    assert lib.primitives_[0].n_demos_ == 2 and lib.primitives_[1].n_demos_ == 1
    assert lib.segments_ == [(0, 200, 0), (200, 400, 1), (400, 600, 0)]
    rebuilt = lib.reconstruct()
    assert rebuilt.shape == y.shape
    assert np.mean((rebuilt - clean) ** 2) < 0.25 * np.mean((y - clean) ** 2)


def test_bic_picks_few_bases_for_smooth_segments_and_does_not_fit_noise() -> None:
    y, clean = two_state_signal()
    lib = sp.PrimitiveLibrary(segmenter=FixedSegmenter([200, 400]), refine=False).fit(y)
    assert all(2 <= k <= 12 for k in lib.n_basis_.values())
    assert np.mean((lib.reconstruct() - y) ** 2) > 0.5 * 0.05**2


def test_fixed_number_of_bases() -> None:
    y, _ = two_state_signal()
    lib = sp.PrimitiveLibrary(segmenter=FixedSegmenter([200, 400]), n_basis=7, refine=False).fit(y)
    assert set(lib.n_basis_.values()) == {7}
    assert lib.primitives_[0].weight_mean_.shape == (7,)


def test_refinement_moves_a_misplaced_boundary_back() -> None:
    y, _ = two_state_signal(seed=1)
    lib = sp.PrimitiveLibrary(segmenter=FixedSegmenter([190, 400]), refine=True, refine_radius=15).fit(y)
    assert abs(lib.change_points_[0] - 200) <= 3


def test_list_of_recordings_and_shapes() -> None:
    y, _ = two_state_signal()
    Y2 = np.column_stack([y, 2 * y])
    lib = sp.PrimitiveLibrary(segmenter=FixedSegmenter([200, 400]), refine=False).fit([Y2, Y2[:500]])
    rebuilt = lib.reconstruct()
    assert [r.shape for r in rebuilt] == [(600, 2), (500, 2)]
    assert isinstance(lib.segments_, list) and len(lib.segments_) == 2
    assert lib.primitives_[0].n_demos_ == 4


def test_paper_trajectory_beats_the_single_promp_baseline() -> None:
    t, y, truth = sp.datasets.paper_trajectory(random_state=0)
    lib = sp.PrimitiveLibrary(segmenter=sp.PeakKMeansSegmenter(random_state=0)).fit(y)
    phi = sp.paper_basis(t, 10)
    baseline = phi @ np.linalg.pinv(phi) @ y
    ours = np.mean((lib.reconstruct() - truth.clean) ** 2)
    assert ours < 0.25 * np.mean((baseline - truth.clean) ** 2)


def test_bad_arguments() -> None:
    y, _ = two_state_signal()
    with pytest.raises(sp.ValidationError, match="max_basis"):
        sp.PrimitiveLibrary(max_basis=0).fit(y)
    with pytest.raises(sp.ValidationError, match="segmenter"):
        sp.PrimitiveLibrary(segmenter="spectral").fit(y)
    with pytest.raises(sp.ValidationError, match="finite"):
        sp.PrimitiveLibrary().fit(np.full(50, np.nan))
