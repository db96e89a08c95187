"""Tests of DeepSegmenter (CPU only, small networks, few epochs, short signals)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="torch (extra segpromp[deep]) is not installed")

from segpromp.exceptions import ValidationError  # noqa: E402
from segpromp.segmentation.base import labels_to_change_points, labels_to_segments  # noqa: E402
from segpromp.segmentation.deep import DeepSegmenter, manifold_penalty  # noqa: E402

FAST = dict(epochs=4, window=16, latent_dim=4, hidden_dim=8, verbose=False)


def two_state(n: int = 400, change: int = 200, seed: int = 0, flip: bool = False) -> np.ndarray:
    """A quiet low level, then a high fast oscillation (or the reverse), 2-D, with a little noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n)
    quiet = np.column_stack([np.zeros(n), np.zeros(n)])
    loud = np.column_stack([3.0 + np.sin(2 * np.pi * t / 8), -2.0 + np.cos(2 * np.pi * t / 8)])
    first, second = (loud, quiet) if flip else (quiet, loud)
    x = np.where((t < change)[:, None], first, second)
    return x + 0.05 * rng.standard_normal((n, 2))


def test_constructing_without_torch_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "torch", None)
    with pytest.raises(ImportError, match=r"segpromp\[deep\]"):
        DeepSegmenter()


def test_import_segpromp_does_not_import_torch() -> None:
    import subprocess

    code = "import sys, segpromp, segpromp.segmentation.deep; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_manifold_penalty_on_hand_made_graph() -> None:
    # nodes f = [0], [1], [3]; node 0's neighbours: 1 (w=1), 2 (w=0.5); node 1's: 0 (w=1), 2 (w=1)
    f_nodes = torch.tensor([[0.0], [1.0]])
    neighbors = np.array([[1, 2], [0, 2]])
    f_all = torch.tensor([[0.0], [1.0], [3.0]])
    stacked = torch.cat([f_nodes, f_all[torch.as_tensor(neighbors.reshape(-1))]])
    weights = torch.tensor([[1.0, 0.5], [1.0, 1.0]])
    value = float(manifold_penalty(stacked, neighbors, weights))
    # Σ W ‖f_i - f_j‖² = 1*1 + 0.5*9 + 1*1 + 1*4 = 10.5; Σ W = 3.5
    rows = np.array([0.0, 1.0, 1.0, 3.0, 0.0, 3.0])
    expected = (10.5 / 3.5) / (2.0 * rows.var())
    assert value == pytest.approx(expected, rel=1e-6)


def test_manifold_penalty_scale_free_and_zero_when_constant_on_edges() -> None:
    rng = np.random.default_rng(0)
    f = torch.as_tensor(rng.standard_normal((12, 3)), dtype=torch.float64)
    neighbors = np.zeros((4, 2), dtype=int)
    weights = torch.as_tensor(rng.uniform(0.1, 1.0, (4, 2)))
    a = float(manifold_penalty(f, neighbors, weights))
    b = float(manifold_penalty(10.0 * f, neighbors, weights))
    assert a == pytest.approx(b, rel=1e-9)
    same = torch.cat([f[:4], f[:4].repeat_interleave(2, dim=0)])  # every neighbour equals its node
    assert float(manifold_penalty(same, neighbors, weights)) == pytest.approx(0.0, abs=1e-12)


def test_contract_invariants() -> None:
    x = two_state()
    seg = DeepSegmenter(random_state=0, **FAST).fit(x)
    n = x.shape[0]
    cps = seg.change_points_
    assert seg.labels_.shape == (n,)
    assert np.all(np.diff(cps) > 0) and np.all((cps > 0) & (cps < n))
    np.testing.assert_array_equal(cps, labels_to_change_points(seg.labels_))
    assert seg.segments_ == labels_to_segments(seg.labels_)
    assert seg.n_states_ == np.unique(seg.labels_).size
    n_windows = seg.embedding_.shape[0]
    assert n_windows == int(np.ceil(n / seg.stride_))
    assert seg.embedding_.shape == (n_windows, 4)
    assert seg.hidden_states_.shape == (n_windows, 16)
    assert len(seg.loss_history_["reconstruction"]) == 4 and len(seg.loss_history_["rnn"]) == 4


def test_does_not_modify_input() -> None:
    x = two_state()
    copy = x.copy()
    DeepSegmenter(random_state=0, **FAST).fit(x)
    np.testing.assert_array_equal(x, copy)


def test_deterministic_for_a_seed() -> None:
    x = two_state()
    a = DeepSegmenter(random_state=3, **FAST).fit(x)
    b = DeepSegmenter(random_state=3, **FAST).fit(x)
    np.testing.assert_array_equal(a.labels_, b.labels_)
    np.testing.assert_array_equal(a.embedding_, b.embedding_)
    np.testing.assert_array_equal(a.hidden_states_, b.hidden_states_)


def test_separable_two_states_found_within_a_few_samples() -> None:
    x = two_state(change=230)
    seg = DeepSegmenter(random_state=0, **FAST).fit(x)
    assert seg.change_points_.size == 1
    assert abs(int(seg.change_points_[0]) - 230) <= 5
    assert seg.n_states_ == 2


def test_labels_consistent_across_two_recordings() -> None:
    a, b = two_state(seed=1), two_state(seed=2, change=150, flip=True)
    seg = DeepSegmenter(random_state=0, **FAST).fit([a, b])
    assert isinstance(seg.labels_, list) and len(seg.labels_) == 2
    assert len(seg.change_points_) == 2 and len(seg.hidden_states_) == 2
    quiet_a, loud_a = seg.labels_[0][20], seg.labels_[0][-20]
    loud_b, quiet_b = seg.labels_[1][20], seg.labels_[1][-20]
    assert quiet_a != loud_a
    assert quiet_a == quiet_b and loud_a == loud_b


def test_states_of_a_joint_fit_are_counted_on_each_recording() -> None:
    """A hold at another position in each recording, then the same oscillation: each recording by
    itself shows two states; on the rows of all, the eigengap counts every recording's hold (5)."""
    t = np.arange(400)
    loud = np.column_stack([3.0 + np.sin(2 * np.pi * t / 8), -2.0 + np.cos(2 * np.pi * t / 8)])
    rng = np.random.default_rng(0)
    recordings = [np.where((t < 200)[:, None], float(offset), loud) + 0.05 * rng.standard_normal((400, 2)) for offset in range(4)]
    seg = DeepSegmenter(random_state=0, **FAST).fit(recordings)
    assert seg.spectral_info_["recording_n_states"] == [2, 2, 2, 2]
    assert seg.n_states_ == 2
    alone = DeepSegmenter(random_state=0, **FAST).fit(recordings[0])
    assert "recording_n_states" not in alone.spectral_info_


def test_joint_number_of_states_is_the_median_of_the_recordings_own() -> None:
    """No one recording decides: three demonstrations that read ten states in their own variations
    do not split the phases of the nine that read three or four."""
    assert DeepSegmenter._joint_state_count([5, 10, 10, 10, 5, 3, 3, 3, 4, 4, 4, 4]) == 4
    assert DeepSegmenter._joint_state_count([3, 4]) == 4  # rounded up
    assert DeepSegmenter._joint_state_count([2]) == 2


def test_torch_global_random_state_is_left_alone() -> None:
    torch.manual_seed(123)
    expected = torch.rand(3)
    torch.manual_seed(123)
    DeepSegmenter(random_state=0, **FAST).fit(two_state())
    assert torch.equal(torch.rand(3), expected)


def test_window_is_the_period_of_the_oscillation_and_lengths_follow_it() -> None:
    x = two_state(n=800, change=400)
    seg = DeepSegmenter(random_state=0, **{**FAST, "window": None}).fit(x)
    assert seg.window_ == 8 and seg.min_duration_ == 8  # the loud phase's period
    long = np.concatenate([x] * 5)  # five times as long, same signal: the same lengths
    seg5 = DeepSegmenter(random_state=0, **{**FAST, "window": None}).fit(long)
    assert (seg5.window_, seg5.stride_, seg5.min_duration_) == (seg.window_, seg.stride_, seg.min_duration_)


def test_window_is_the_period_at_which_a_pattern_repeats() -> None:
    """A 60-step pattern whose second harmonic is the stronger: the spectral peak is at 30 steps, but
    a window of 30 would see half a pattern, so the window is the 60 steps at which it repeats."""
    rng = np.random.default_rng(0)
    t = np.arange(2400)
    pattern = 0.6 * np.sin(2 * np.pi * t / 60) + np.sin(2 * np.pi * t / 30 + 1.0)
    x = np.column_stack([pattern, np.roll(pattern, 7)]) + 0.2 * rng.standard_normal((t.size, 2))
    seg = DeepSegmenter(random_state=0, **{**FAST, "window": None}).fit(x)
    assert seg.window_ == pytest.approx(60, abs=1)


def test_window_without_a_period_is_the_time_the_motion_takes_to_leave_its_noise() -> None:
    """Moves between holds have no period: the window is :func:`motion_scale` of the z-scored recording,
    and played twice as slowly, about twice as long (a length from the signal, not from the recording)."""
    import segpromp as sp
    from segpromp.segmentation.deep import _z_scored
    from segpromp.segmentation.features import fundamental_period, motion_scale

    clean, _ = sp.datasets.synthetic_task(8_000, 8, n_dims=3, noise_level=0.0, period_range=(2.0, 50.0), kinds=("hold", "reach"), random_state=0)
    noise = 0.02 * np.random.default_rng(0).standard_normal((2 * clean.shape[0], 3))
    y = clean + noise[: clean.shape[0]]
    z = _z_scored([y])[0]
    assert fundamental_period([z]) is None or fundamental_period([z]) < 8
    seg = DeepSegmenter(random_state=0, **{**FAST, "window": None}).fit(y)
    assert seg.window_ == motion_scale([z]) > 8
    slow = DeepSegmenter(random_state=0, **{**FAST, "window": None}).fit(np.repeat(clean, 2, axis=0) + noise)  # the same noise per step
    assert slow.window_ == pytest.approx(2 * seg.window_, rel=0.25)


def test_descriptors_read_at_least_the_motion_scale(monkeypatch: pytest.MonkeyPatch) -> None:
    """The raw descriptors' ``w0`` is the stride or, where longer, the steps the motion takes to leave its
    noise: on moves between holds (window = motion scale, stride a fifth of it) the motion scale."""
    import segpromp as sp
    from segpromp.segmentation import deep
    from segpromp.segmentation.deep import _z_scored, descriptor_scale
    from segpromp.segmentation.features import motion_scale

    x = two_state(n=800, change=400)  # an oscillation of period 8: stride 2, motion at once out of the noise
    assert descriptor_scale(_z_scored([x]), 2) == 2
    y, _ = sp.datasets.synthetic_task(8_000, 8, n_dims=3, period_range=(2.0, 50.0), kinds=("hold", "reach"), random_state=0)
    z = _z_scored([y])
    assert descriptor_scale(z, 3) == motion_scale(z) > 3
    read, original = [], deep.local_descriptors

    def spy(scaled, w0, **kwargs):  # type: ignore[no-untyped-def]
        read.append(w0)
        return original(scaled, w0, **kwargs)

    monkeypatch.setattr(deep, "local_descriptors", spy)
    seg = DeepSegmenter(random_state=0, **{**FAST, "window": None}).fit(y)
    assert read == [motion_scale(z)] and seg.stride_ < read[0]


def test_more_than_ten_recurring_states_are_found() -> None:
    """Twelve amplitudes of one oscillation, each performed twice: no fixed cap of ten states, as many as the graph can hold."""
    from segpromp.segmentation.metrics import covering

    rng = np.random.default_rng(0)
    order = np.concatenate([rng.permutation(12), rng.permutation(12)])
    t = np.arange(120)
    cycle = np.column_stack([np.sin(2 * np.pi * t / 12), np.cos(2 * np.pi * t / 12)])
    x = np.concatenate([0.25 * 1.4**k * cycle for k in order])
    x += 0.02 * rng.standard_normal(x.shape)
    seg = DeepSegmenter(random_state=0, **{**FAST, "window": None}).fit(x)
    assert seg.spectral_info_["n_states"] == 12
    assert covering(np.arange(120, x.shape[0], 120), seg.change_points_, x.shape[0]) > 0.95


def test_a_reach_slower_than_a_window_is_not_a_hold() -> None:
    """Holds, minimum-jerk reaches of 2 000 steps and an oscillation of period 20 (the window): over one
    window a reach barely leaves its noise, over sixteen it does (features.log_speeds); without the speeds
    the covering is 0.61."""
    from segpromp.segmentation.metrics import covering

    rng = np.random.default_rng(0)
    direction = np.array([1.0, 0.5, -0.3]) / np.linalg.norm([1.0, 0.5, -0.3])
    parts, position = [], np.zeros(3)
    for kind in ("hold", "reach", "oscillation", "hold", "reach", "oscillation", "hold"):
        if kind == "hold":
            part = np.repeat(position[None], 800, axis=0)
        elif kind == "reach":
            s = np.linspace(0.0, 1.0, 2000)[:, None]
            part = position + (10 * s**3 - 15 * s**4 + 6 * s**5) * (rng.uniform(-1.5, 1.5, 3) - position)
        else:
            part = position + 0.5 * np.sin(2 * np.pi * np.arange(1, 801)[:, None] / 20) * direction
        parts.append(part)
        position = part[-1]
    x = np.concatenate(parts) + 0.02 * rng.standard_normal((sum(len(p) for p in parts), 3))
    truth = np.cumsum([len(p) for p in parts])[:-1]
    seg = DeepSegmenter(random_state=0, **{**FAST, "window": None}).fit(x)
    assert seg.window_ == 20
    assert covering(truth, seg.change_points_, x.shape[0]) > 0.7


def test_a_recordings_offset_is_not_a_state() -> None:
    """The same two phases in three recordings, each shifted as a whole (another start, a sensor placed
    elsewhere): fitted together, each one's rows centred on their own mean, they share their labels."""
    from sklearn.metrics import adjusted_rand_score

    changes = (150, 190, 230)
    recordings = [two_state(seed=s, change=c) + 2.0 * s for s, c in enumerate(changes)]
    seg = DeepSegmenter(random_state=0, **FAST).fit(recordings)
    for found, change in zip(seg.change_points_, changes):
        assert found.size == 1 and abs(int(found[0]) - change) <= 5
    truth = np.concatenate([np.arange(400) >= c for c in changes])
    assert adjusted_rand_score(truth, np.concatenate(seg.labels_)) > 0.95


def test_many_short_phases_of_a_long_recording_are_found() -> None:
    """40 phases of 150 steps: no fraction of the recording bounds their number (5 % of it would
    be 300 steps, twice a phase)."""
    from segpromp.segmentation.metrics import covering

    x = np.concatenate([two_state(n=300, change=150, seed=s) for s in range(20)])
    truth = np.arange(150, 6000, 150)
    seg = DeepSegmenter(random_state=0, **{**FAST, "window": None}).fit(x)
    assert seg.change_points_.size >= 35
    assert covering(truth, seg.change_points_, x.shape[0]) > 0.85


def test_nearest_windows_are_coded_only_when_asked_and_keep_clear_phases(monkeypatch: pytest.MonkeyPatch) -> None:
    """``nearest_windows=True`` reads each window's nearest window (one window away or more) and, on
    phases the states already tell apart, finds them as well as the states alone."""
    from segpromp.segmentation import deep
    from segpromp.segmentation.metrics import covering

    calls, nearest_rows = [], deep.nearest_rows

    def spy(rows: np.ndarray, exclusion: int) -> np.ndarray | None:
        calls.append(exclusion)
        return nearest_rows(rows, exclusion)

    monkeypatch.setattr(deep, "nearest_rows", spy)
    x = np.concatenate([two_state(n=300, change=150, seed=s) for s in range(6)])
    truth = np.arange(150, 1800, 150)
    plain = DeepSegmenter(random_state=0, **{**FAST, "window": None}).fit(x)
    assert calls == []
    seg = DeepSegmenter(random_state=0, nearest_windows=True, **{**FAST, "window": None}).fit(x)
    assert calls == [seg._horizon()]  # one recording, windows closer than one window excluded
    assert covering(truth, seg.change_points_, x.shape[0]) > 0.85
    assert covering(truth, plain.change_points_, x.shape[0]) > 0.85


def test_penalty_trades_change_points() -> None:
    from segpromp.datasets import synthetic_task

    y, _ = synthetic_task(n_steps=3000, n_segments=8, n_dims=3, period_range=(10.0, 40.0), random_state=2)
    fits = [DeepSegmenter(random_state=0, penalty=p, **{**FAST, "window": None}).fit(y) for p in (0.0, 1.0, 10.0)]
    counts = [f.change_points_.size for f in fits]
    assert counts[0] >= counts[1] >= counts[2]
    assert fits[1].penalty_ > 0 and fits[0].penalty_ == 0


def test_given_number_of_states_is_used() -> None:
    x = np.concatenate([two_state(seed=0), two_state(seed=1)[::-1] + 10.0])
    seg = DeepSegmenter(random_state=0, n_states=3, **FAST).fit(x)
    assert seg.n_states_ <= 3  # short runs may be merged away, never more


def test_progress_is_a_live_bar_on_a_terminal_and_a_few_lines_in_a_log(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    x = two_state()
    epochs = 20
    DeepSegmenter(random_state=0, **{**FAST, "epochs": epochs, "verbose": True}).fit(x)
    log = capsys.readouterr().err  # stderr is not a terminal: plain lines, at most one per 10 %
    assert "\r" not in log and "autoencoder" in log and "RNN" in log
    assert len([line for line in log.splitlines() if "autoencoder" in line]) <= 12
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    DeepSegmenter(random_state=0, **{**FAST, "verbose": True}).fit(x)
    assert "\r" in capsys.readouterr().err  # a live bar on a terminal
    DeepSegmenter(random_state=0, **FAST).fit(x)
    assert capsys.readouterr().err == ""


def test_cuda_falls_back_with_a_warning_when_unavailable() -> None:
    if torch.cuda.is_available():
        pytest.skip("CUDA is available here")
    with pytest.warns(RuntimeWarning, match="CUDA"):
        DeepSegmenter(random_state=0, device="cuda", **FAST).fit(two_state())


@pytest.mark.parametrize(
    "params, match",
    [
        ({"window": 1}, "window"),
        ({"epochs": 0}, "epochs"),
        ({"latent_dim": 0}, "latent_dim"),
        ({"manifold_weight": -1.0}, "manifold_weight"),
        ({"n_states": 0}, "n_states"),
        ({"latent_dim": 10**6}, "latent_dim"),
        ({"penalty": -1.0}, "penalty"),
        ({"penalty": float("nan")}, "penalty"),
        ({"min_duration": 0}, "min_duration"),
        ({"window": 10**6}, "window"),
        ({"verbose": "yes"}, "verbose"),
        ({"nearest_windows": 1}, "nearest_windows"),
        ({"device": 3}, "device"),
        ({"device": "nonsense"}, "device"),
        ({"random_state": "seed"}, "random_state"),
    ],
)
def test_bad_parameters(params: dict, match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        DeepSegmenter(**{**FAST, **params}).fit(two_state())


def test_bad_input() -> None:
    with pytest.raises(ValidationError, match="X"):
        DeepSegmenter(**FAST).fit(np.array([1.0, np.nan, 2.0]))


def test_segmentation_and_embedding_plots(tmp_path) -> None:
    pytest.importorskip("matplotlib", reason="matplotlib (extra segpromp[plot]) is not installed")
    from segpromp.plotting import plot_embedding, plot_segmentation, save_figure

    x = two_state()
    seg = DeepSegmenter(random_state=0, **FAST).fit(x)
    fig = plot_segmentation(x, seg.change_points_, seg.labels_, true_change_points=[200])
    assert fig.axes[0].get_legend() is not None
    assert save_figure(fig, tmp_path / "seg.png").stat().st_size > 0
    window_labels = seg.labels_[:: seg.stride_]
    fig = plot_embedding(seg.hidden_states_, window_labels)
    assert len(fig.axes[0].collections) == np.unique(window_labels).size
    assert save_figure(fig, tmp_path / "emb.png").stat().st_size > 0
    with pytest.raises(ValidationError, match="labels"):
        plot_embedding(seg.hidden_states_, window_labels[:-1])


def test_state_count_is_the_eigengap_beyond_a_drifts():
    from segpromp.segmentation.deep.states import _chain_corrected_eigengap

    chain = np.arange(11.0) ** 2 / 100.0  # λ_k ∝ (k − 1)²: the graph of a drift without states
    stepped = chain * np.where(np.arange(11) >= 4, 1.5, 1.0)  # 4 states: λ_5 on stand out
    ratios = stepped[2:] / stepped[1:-1]
    assert int(np.argmax(ratios)) + 2 == 2  # the plain relative gap: 4 at two states, whatever the data
    assert _chain_corrected_eigengap(stepped) == 4
    assert _chain_corrected_eigengap(np.array([0.0, 0.5])) == 1


def test_a_drifting_trajectorys_graph_has_the_chains_eigengaps():
    """The premise of the correction, on the graph DeepSegmenter clusters: a 30-D random walk's gaps are the chain's."""
    from segpromp.segmentation.spectral import spectral_state_labels

    walk = np.cumsum(np.random.default_rng(0).standard_normal((3000, 30)), axis=0)
    lam = spectral_state_labels(walk, n_states=1, random_state=0, max_landmarks=800, max_states=10)[1]["eigenvalues"]
    k = np.arange(2, 5, dtype=float)
    np.testing.assert_allclose(lam[2:5] / lam[1:4], (k / (k - 1.0)) ** 2, rtol=0.1)
