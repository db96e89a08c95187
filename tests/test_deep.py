"""Tests of DeepSegmenter (CPU only, small networks, few epochs, short signals)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="torch (extra segpromp[deep]) is not installed")

from segpromp.exceptions import ValidationError  # noqa: E402
from segpromp.segmentation.base import labels_to_change_points, labels_to_segments  # noqa: E402
from segpromp.segmentation.deep import DeepSegmenter, _raw_features, dominant_period, manifold_penalty  # noqa: E402

FAST = dict(epochs=4, window=16, latent_dim=4, hidden_dim=8, max_train_windows=256, verbose=False)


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


def test_dominant_period_of_a_sine() -> None:
    t = np.arange(1000)
    x = np.sin(2 * np.pi * t / 50)[:, None]
    assert dominant_period([x]) == 50


def test_raw_features_one_row_per_window_and_amplitude_phase_invariant() -> None:
    t = np.arange(1000)
    amp = np.where(t < 500, 1.0, 0.3)
    x = (amp * np.sin(2 * np.pi * t / 100))[:, None]
    (f,) = _raw_features([x], 10)
    assert f.shape == (100, 4)  # amplitude + level, slope, spread of one channel
    amplitude = f[:, 0]
    # within each half the quadrature amplitude is about constant, and it tells the halves apart
    assert np.ptp(amplitude[10:40]) < 0.25 * amplitude[10:40].mean()
    assert amplitude[10:40].mean() > 2.0 * amplitude[60:90].mean()


def test_raw_amplitude_has_no_spike_at_a_jump() -> None:
    # the paper's obstacle: a slow sine scaled by 0.3 over 100 steps jumps at both ends; the
    # local slope of every window straddling a jump is huge, the amplitude must not follow it
    t = np.arange(1000)
    x = np.sin(2 * np.pi * t / 500) + 0.02 * np.random.RandomState(0).standard_normal(1000)
    x[400:500] *= 0.3
    (f,) = _raw_features([x[:, None]], 10)
    amplitude = f[:, 0]
    plateau = np.median(np.r_[amplitude[5:35], amplitude[55:95]])
    assert plateau == pytest.approx(1.0, abs=0.1)
    assert amplitude[35:56].max() < 1.2 * plateau  # around the jumps; a mean over the windows peaks at about 3
    assert np.median(amplitude[42:48]) == pytest.approx(0.3, abs=0.05)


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


def test_jumps_of_a_piecewise_smooth_recording_are_the_change_points() -> None:
    """The paper's trajectory is a noisy sine cut by jumps: the jump scan's model fits it and its
    jumps are the change points, unrefined; the two-state signal's oscillation fails the check."""
    from segpromp.datasets import paper_trajectory
    from segpromp.segmentation.jumps import jump_scan
    from segpromp.segmentation.metrics import covering

    _, y, truth = paper_trajectory(random_state=8)
    seg = DeepSegmenter(random_state=0, epochs=4, latent_dim=4, hidden_dim=8, max_train_windows=256, verbose=False)
    seg.fit(y)
    assert seg.window_ == 50 and seg.jump_scan_.model_fits
    np.testing.assert_array_equal(seg.change_points_, jump_scan(y[:, None] / y.std(), radius=25, alpha=0.05, min_size=50, n_scales=2).change_points)
    assert covering(truth.change_points, seg.change_points_, y.size) > 0.85
    assert np.unique(seg.labels_[truth.change_points[0] + 5 : truth.change_points[1] - 5]).size == 1
    two = DeepSegmenter(random_state=0, **FAST).fit(two_state(change=230))
    assert not two.jump_scan_.model_fits
    # segmented with another recording, the jumps stay change points (a segment between
    # jumps becomes a state of its own where no recurring state differs from its neighbour's)
    _, other, _ = paper_trajectory(random_state=3)
    joint = DeepSegmenter(random_state=0, epochs=4, latent_dim=4, hidden_dim=8, max_train_windows=256, verbose=False)
    joint.fit([y, other])
    assert all(scan.model_fits for scan in joint.jump_scan_)
    np.testing.assert_array_equal(joint.change_points_[0], seg.change_points_)


def test_labels_consistent_across_two_recordings() -> None:
    a, b = two_state(seed=1), two_state(seed=2, change=150, flip=True)
    seg = DeepSegmenter(random_state=0, **FAST).fit([a, b])
    assert isinstance(seg.labels_, list) and len(seg.labels_) == 2
    assert len(seg.change_points_) == 2 and len(seg.hidden_states_) == 2
    quiet_a, loud_a = seg.labels_[0][20], seg.labels_[0][-20]
    loud_b, quiet_b = seg.labels_[1][20], seg.labels_[1][-20]
    assert quiet_a != loud_a
    assert quiet_a == quiet_b and loud_a == loud_b


def test_given_number_of_states_is_used() -> None:
    x = np.concatenate([two_state(seed=0), two_state(seed=1)[::-1] + 10.0])
    seg = DeepSegmenter(random_state=0, n_states=3, **FAST).fit(x)
    assert seg.n_states_ <= 3  # short runs may be merged away, never more


def test_progress_bar_on_stderr_only_when_verbose(capsys: pytest.CaptureFixture[str]) -> None:
    x = two_state()
    DeepSegmenter(random_state=0, **{**FAST, "verbose": True}).fit(x)
    err = capsys.readouterr().err
    assert "autoencoder" in err and "RNN" in err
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
        ({"learning_rate": 0.0}, "learning_rate"),
        ({"refine": "yes"}, "refine"),
        ({"alpha": 0.0}, "alpha"),
        ({"jump_alpha": 1.5}, "jump_alpha"),
        ({"cut_threshold": float("nan")}, "cut_threshold"),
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


def test_segments_cut_inside_one_state_become_a_new_state_unless_states_are_fixed() -> None:
    from segpromp.segmentation.deep import _label_segments

    labels = np.array([0, 0, 0, 0, 0, 0, 1, 1, 1])
    cps = np.array([3, 6])
    new, next_state = _label_segments(labels, cps, next_state=2)
    assert new.tolist() == [0, 0, 0, 2, 2, 2, 1, 1, 1] and next_state == 3
    kept, _ = _label_segments(labels, cps, next_state=None)
    assert kept.tolist() == labels.tolist()
    # a segment takes its most frequent state that differs from the previous one
    mixed, _ = _label_segments(np.array([0, 0, 0, 1, 0, 0, 2, 2]), np.array([3, 6]), next_state=3)
    assert mixed.tolist() == [0, 0, 0, 1, 1, 1, 2, 2]


def test_a_regime_change_inside_one_learned_state_needs_the_bonferroni_level() -> None:
    """A graph cut inside a run of one state must clear ``Φ⁻¹(1 - alpha / T)``; a cut where the
    states switch within reach only ``cut_threshold`` (already applied by the graph search)."""
    from scipy.stats import norm

    from segpromp.segmentation.deep import _cuts_the_states_allow

    reach, level = 50, 0.01 / 3000
    limit = norm.isf(level)
    assert 4.4 < limit < 4.6
    labels = np.zeros(3000, dtype=np.intp)
    labels[1995:] = 1  # the per-step states of windows every 10 steps: state 1 from step 1995
    cuts = np.array([1000, 1000, 1980, 2600])
    z = np.array([limit - 0.01, limit + 0.01, 3.1, 3.1])
    kept = _cuts_the_states_allow(cuts, z, labels, reach, level)
    # inside state 0: only the stronger one; next to the switch: kept; inside state 1: dropped
    assert kept.tolist() == [1000, 1980]
    # the reach decides what "within the run" means: 55 steps before the switch is out of it
    assert _cuts_the_states_allow(np.array([1940]), np.array([3.1]), labels, reach, level).size == 0
    assert _cuts_the_states_allow(np.array([1945]), np.array([3.1]), labels, reach, level).tolist() == [1945]
    assert _cuts_the_states_allow(np.array([], dtype=np.intp), np.array([]), labels, reach, level).size == 0


def test_an_unmatched_phase_at_an_end_of_a_recording_becomes_a_state() -> None:
    """Windows of one state in a tight cloud, then a sweep away from it at the end, its windows
    labelled with the cloud's state: the sweep's windows match nothing of their state (their
    nearest non-overlapping windows are far), so the final run becomes a state of its own."""
    from segpromp.segmentation.deep import _end_phases_apart

    rng = np.random.default_rng(0)
    cloud = 0.1 * rng.standard_normal((90, 2))
    sweep = 5.0 + np.arange(10)[:, None] * np.ones((1, 2))  # consecutive windows √2 apart
    features = np.concatenate([cloud, sweep])
    labels = [np.zeros(100, dtype=np.intp)]
    (out,) = _end_phases_apart(labels, features, overlap=5, min_windows=3)
    assert out.tolist() == [0] * 90 + [1] * 10
    # at the start just as well
    (head,) = _end_phases_apart([np.zeros(100, dtype=np.intp)], features[::-1].copy(), overlap=5, min_windows=3)
    assert head.tolist() == [1] * 10 + [0] * 90
    # shorter than a phase, or in the middle of the recording: left as it is
    assert _end_phases_apart(labels, features, overlap=5, min_windows=11)[0].tolist() == labels[0].tolist()
    middle = np.concatenate([cloud[:45], sweep, cloud[45:]])
    assert _end_phases_apart(labels, middle, overlap=5, min_windows=3)[0].tolist() == labels[0].tolist()
    # fitted with a second recording that has the same final sweep, the sweep is matched
    twice = _end_phases_apart([labels[0], labels[0].copy()], np.concatenate([features, features + 0.01]), 5, 3)
    assert all(lab.tolist() == labels[0].tolist() for lab in twice)


def test_a_switch_inside_one_smooth_motion_is_not_confirmed_by_lines() -> None:
    """On a slow, noise-free wave the F-test calls any split significant, but two lines do not
    fit there, so only the graph could confirm the switches (and it does not); at a jump in a
    noisy signal the lines fit and the F-test confirms although the graph does not."""
    from segpromp.segmentation.cuts import split_statistic
    from segpromp.segmentation.deep import _confirmed_switches
    from segpromp.segmentation.spectral import prune_boundaries

    p = {"alpha": 0.01, "cut_threshold": 3.0}
    graph = dict(window=40, step=8, database_step=1)
    t = np.arange(1200)
    wave = np.sin(2 * np.pi * t / 600)[:, None]
    switches = np.array([300, 900])
    assert prune_boundaries(wave, switches, radius=40).tolist() == [300, 900]
    assert _confirmed_switches(wave, switches, 40, graph, p).size == 0
    # several recordings: the switches of the joint clustering stand on the F-test alone
    assert _confirmed_switches(wave, switches, 40, graph, p, lines_must_fit=False).tolist() == [300, 900]

    rng = np.random.default_rng(0)
    jump = np.where(t[:160] < 80, 0.0, 1.0)[:, None] + 0.1 * rng.standard_normal((160, 1))
    assert split_statistic(jump, split=80, **graph) < p["cut_threshold"]
    assert _confirmed_switches(jump, np.array([80]), 40, graph, p).tolist() == [80]
    # where the jump scan has taken the F-test's place, only the graph confirms
    assert _confirmed_switches(jump, np.array([80]), 40, graph, p, level_test=False).size == 0


def test_an_end_phase_too_short_for_the_graph_is_confirmed_by_the_f_test() -> None:
    """A smooth final move shorter than two windows: lines do not fit it and the graph cannot
    test it (it reaches no two windows after the switch), so the F-test decides and keeps it;
    switches inside the wave stay unconfirmed."""
    from segpromp.segmentation.cuts import split_statistic
    from segpromp.segmentation.deep import _confirmed_switches
    from segpromp.segmentation.spectral import prune_boundaries, two_line_misfit

    p = {"alpha": 0.01, "cut_threshold": 3.0}
    graph = dict(window=40, step=8, database_step=1)
    t = np.arange(1200)
    wave = np.sin(2 * np.pi * t / 600)
    wave[1140:] += 0.004 * (t[1140:] - 1140) ** 2  # the last 60 steps: a curved move away
    wave = wave[:, None]
    switches = np.array([300, 900, 1140])
    assert prune_boundaries(wave, switches, radius=40).tolist() == [300, 900, 1140]
    assert two_line_misfit(wave, 1140, radius=20, lo=900) > 4.0
    assert split_statistic(wave, split=1140, lo=900, **graph) < p["cut_threshold"]
    assert _confirmed_switches(wave, switches, 40, graph, p).tolist() == [1140]


def test_switches_are_tested_by_backward_elimination() -> None:
    """Spurious switches more than a window from a change of frequency are dropped and the
    change is then tested on the longer stretch; between recurring states (A B A B ...)
    every switch is tested against its two neighbouring phases only, and all stand."""
    from segpromp.segmentation.deep import _confirmed_switches

    p = {"alpha": 0.01, "cut_threshold": 3.0}
    graph = dict(window=40, step=4, database_step=1)
    rng = np.random.default_rng(0)
    t = np.arange(1200)
    x = np.where(t < 600, np.sin(2 * np.pi * t / 40), np.sin(2 * np.pi * t / 13))[:, None]
    x = x + 0.1 * rng.standard_normal((1200, 1))
    assert _confirmed_switches(x, np.array([540, 600, 660]), 40, graph, p).tolist() == [600]
    assert _confirmed_switches(x, np.array([200, 540, 600, 660, 1000]), 40, graph, p).tolist() == [600]

    t = np.arange(1800)
    period = np.where((t // 300) % 2 == 0, 40, 13)
    x = np.sin(2 * np.pi * np.cumsum(1 / period))[:, None] + 0.1 * rng.standard_normal((1800, 1))
    switches = [300, 600, 900, 1200, 1500]
    assert _confirmed_switches(x, np.array(switches), 40, graph, p).tolist() == switches
    assert _confirmed_switches(x, np.array([300, 450, 600, 900, 1200, 1500]), 40, graph, p).tolist() == switches


def test_a_smooth_noisy_recording_without_jumps_is_left_to_the_state_switches(monkeypatch: pytest.MonkeyPatch) -> None:
    """Holds and minimum-jerk moves with sensor noise: a quadratic fits every stretch, so the jump
    model fits, but there is no jump; the segmentation is the one made without the jump scan."""
    from segpromp.segmentation import jumps

    rng = np.random.default_rng(1)
    s = np.linspace(0.0, 1.0, 200)
    move = 10 * s**3 - 15 * s**4 + 6 * s**5
    start, goal = np.array([0.0, 0.5]), np.array([1.0, -0.5])
    x = np.concatenate([np.repeat(start[None], 250, 0), start + np.outer(move, goal - start), np.repeat(goal[None], 250, 0)])
    x = x + 0.05 * rng.standard_normal(x.shape)
    params = dict(random_state=0, epochs=4, latent_dim=4, hidden_dim=8, max_train_windows=256, verbose=False)
    seg = DeepSegmenter(**params).fit(x)
    assert seg.jump_scan_.model_fits and seg.jump_scan_.change_points.size == 0
    monkeypatch.setattr(jumps.JumpScan, "model_fits", property(lambda self: False))
    np.testing.assert_array_equal(DeepSegmenter(**params).fit(x).labels_, seg.labels_)
