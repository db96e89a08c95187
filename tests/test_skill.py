"""Skill: phase graph, stroke and rhythmic primitives, quaternions, generation, files, CLI."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.ndimage import uniform_filter1d
from scipy.spatial.transform import Rotation

import segpromp as sp
from segpromp.basis import VonMisesBasis
from segpromp.cli import main
from segpromp.exceptions import ModelFileError, ValidationError
from segpromp.orientation import QuaternionChart
from segpromp.rhythmic import RhythmicProMP, oscillation_share
from segpromp.segmentation.base import BaseSegmenter
from segpromp.skill import _align, _edit_distance, _reference_order


class GivenLabels(BaseSegmenter):
    """A segmenter that returns the labels it was given (the oracle)."""

    def __init__(self, labels=None):
        self.labels = labels

    def _fit_labels(self, recordings):
        return [np.asarray(lab) for lab in self.labels]


def _min_jerk(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)[:, None]
    return a + (b - a) * (10 * s**3 - 15 * s**4 + 6 * s**5)


def task_demos(n_demos: int = 6, seed: int = 0, quaternions: bool = False, contexts: bool = False, amplitude: float = 0.03,
               spread: float = 0.1):
    """Reach → grate → retreat (:func:`segpromp.datasets.grating_task`); labels 0, 1, 2 for the three phases."""
    data = sp.datasets.grating_task(n_demos, amplitude, spread, quaternions, random_state=seed)
    return (data.demos, data.labels, data.contexts) if contexts else (data.demos, data.labels)


def amplitude(xyz: np.ndarray) -> float:
    return float(np.linalg.norm((xyz - uniform_filter1d(xyz, 41, axis=0, mode="nearest")).std(axis=0)))


@pytest.fixture(scope="module")
def fitted():
    demos, labels = task_demos()
    return demos, labels, sp.Skill(segmenter=GivenLabels(labels), structure="phases", random_state=0).fit(demos)


# ----------------------------------------------------------------------------- bases
@settings(max_examples=30, deadline=None)
@given(st.integers(2, 20), st.floats(-20, 20))
def test_von_mises_basis_is_periodic_partition_of_unity(n_basis, theta):
    basis = VonMisesBasis(n_basis)
    values = basis(np.array([theta, theta + 2 * np.pi]))
    np.testing.assert_allclose(values[0], values[1], atol=1e-9)
    np.testing.assert_allclose(values.sum(axis=1), 1.0)
    step = 1e-6
    numeric = (basis(np.array([theta + step])) - basis(np.array([theta - step]))) / (2 * step)
    np.testing.assert_allclose(basis.derivative(np.array([theta])), numeric, atol=1e-5)


def test_oscillation_share_separates_strokes_from_oscillations():
    t = np.linspace(0, 1, 500)[:, None]
    assert oscillation_share(np.sin(2 * np.pi * 10 * t) + t) > 0.8
    assert oscillation_share(_min_jerk(np.zeros(2), np.ones(2), 500)) < 0.1


def test_rhythmic_promp_recovers_frequency_and_amplitude_of_out_of_phase_demos():
    rng = np.random.RandomState(1)
    tau = np.arange(600)
    demos = [np.column_stack([0.5 * np.sin(2 * np.pi * tau / 50 + rng.uniform(0, 6.3)), np.full(600, 1.0)]) for _ in range(8)]
    model = RhythmicProMP().fit(demos)
    np.testing.assert_allclose(model.frequencies_, 1 / 50, rtol=0.02)
    features, velocity = model.design(np.linspace(0, 1, 600), 599.0, 1 / 50, 0.0)
    mean = features @ model.weight_mean_.reshape(2, -1).T
    assert mean[:, 0].std() == pytest.approx(0.5 / np.sqrt(2), rel=0.05)  # a time average of them would be ~0
    assert np.abs(mean[:, 1] - 1.0).max() < 1e-3
    numeric = np.gradient(mean[:, 0])
    np.testing.assert_allclose((velocity @ model.weight_mean_.reshape(2, -1).T)[5:-5, 0], numeric[5:-5], atol=2e-3)


# ------------------------------------------------------------------------- structure
def test_reference_order_is_the_mode_then_the_medoid():
    assert _reference_order([(0, 1, 0), (0, 1, 0), (0, 1, 2, 0)]) == (0, 1, 0)
    assert _reference_order([(0, 1, 2), (0, 2), (0, 1)]) == (0, 1, 2)
    assert _align((0, 1, 3, 0), (0, 1, 0)) == [0, 1, -1, 2]
    # a run in another state where the order has a phase is that phase (the approach of another session)
    assert _align((4, 1), (3, 1, 2)) == [0, 1]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 3), min_size=1, max_size=7), st.lists(st.integers(0, 3), min_size=1, max_size=7))
def test_align_is_an_alignment_of_least_edit_distance(sequence, order):
    match = _align(tuple(sequence), tuple(order))
    matched = [(i, j) for i, j in enumerate(match) if j >= 0]
    assert all(j1 < j2 for (_, j1), (_, j2) in zip(matched, matched[1:]))  # in order, each phase at most once
    substitutions = sum(sequence[i] != order[j] for i, j in matched)
    cost = (len(sequence) - len(matched)) + (len(order) - len(matched)) + substitutions
    assert cost == _edit_distance(tuple(sequence), tuple(order))


def test_fit_learns_phase_graph_kinds_and_durations(fitted):
    demos, labels, skill = fitted
    graph = skill.phase_order_
    assert graph.order == (0, 1, 2)
    np.testing.assert_array_equal(graph.transitions, [[0, 6, 0], [0, 0, 6], [0, 0, 0]])
    np.testing.assert_array_equal(graph.starts, [6, 0, 0])
    np.testing.assert_array_equal(graph.ends, [0, 0, 6])
    assert skill.kinds_ == ["stroke", "rhythmic", "stroke"]
    np.testing.assert_array_equal(skill.durations_[1].steps, [np.count_nonzero(lab == 1) for lab in labels])
    assert isinstance(skill.primitives_[1], RhythmicProMP)
    assert "state 0" in str(graph)


def test_the_mean_execution_gives_each_stroke_phase_its_mean_demonstrated_duration(fitted):
    demos, labels, skill = fitted
    run = skill.generate()
    for phase in (0, 2):  # the strokes; the rhythmic phase rounds to whole cycles
        steps = [np.count_nonzero(lab == phase) for lab in labels]
        assert skill.durations_[phase].typical == pytest.approx(np.mean(skill.durations_[phase].seconds))
        # a phase of duration d spans round(d / dt) + 1 samples; neighbours share their boundary sample
        assert abs(np.count_nonzero(run.phases == phase) - np.mean(steps)) <= 1.5


def test_a_state_at_two_places_of_the_task_gets_two_primitives():
    demos, labels = task_demos()
    labels = [np.where(lab == 2, 0, lab) for lab in labels]  # approach and retreat share a state
    skill = sp.Skill(segmenter=GivenLabels(labels), structure="phases").fit(demos)
    assert skill.phase_order_.order == (0, 1, 0)
    assert skill.n_phases_ == 3


# ------------------------------------------------------------------------ generation
def test_generate_reaches_start_and_goal_and_is_continuous(fitted):
    demos, _, skill = fitted
    start, goal = demos[0][0] + [0.02, -0.01, 0.0], demos[0][-1] + [0.0, 0.03, 0.01]
    run = skill.generate(start=start, goal=goal)
    np.testing.assert_allclose(run.trajectory[0], start, atol=1e-6)
    np.testing.assert_allclose(run.trajectory[-1], goal, atol=1e-6)
    p99 = np.percentile(np.concatenate([np.linalg.norm(np.diff(d, axis=0), axis=1) for d in demos]), 99)
    assert np.linalg.norm(np.diff(run.trajectory, axis=0), axis=1).max() <= 5 * p99
    # velocity is continuous across the phase boundaries too
    for boundary in np.flatnonzero(np.diff(run.phases)) + 1:
        before, after = run.trajectory[boundary - 1] - run.trajectory[boundary - 2], run.trajectory[boundary + 1] - run.trajectory[boundary]
        assert np.linalg.norm(after - before) < 0.5 * p99 + 1e-3
    assert run.trajectory.shape == run.std.shape == (len(run.t), 3)
    assert np.all(np.diff(run.t) > 0)
    assert list(dict.fromkeys(run.phases)) == [0, 1, 2]


def test_generated_oscillation_keeps_the_demonstrations_amplitude(fitted):
    demos, labels, skill = fitted
    run = skill.generate(start=demos[0][0])
    demo_amp = np.median([amplitude(d[lab == 1]) for d, lab in zip(demos, labels)])
    assert amplitude(run.trajectory[run.phases == 1]) == pytest.approx(demo_amp, rel=0.3)
    stroke = sp.ProMP(n_basis=30).fit([d[lab == 1] for d, lab in zip(demos, labels)])
    assert amplitude(stroke.mean(sp.phase_grid(400))) < 0.5 * demo_amp  # what the rhythmic primitive avoids


def test_sampling_is_reproducible_and_varies_with_the_seed(fitted):
    demos, _, skill = fitted
    a, b = skill.generate(start=demos[0][0], sample=True, random_state=3), skill.generate(start=demos[0][0], sample=True, random_state=3)
    np.testing.assert_array_equal(a.trajectory, b.trajectory)
    c = skill.generate(start=demos[0][0], sample=True, random_state=4)
    assert a.trajectory.shape != c.trajectory.shape or not np.allclose(a.trajectory, c.trajectory)
    np.testing.assert_allclose(a.trajectory[0], demos[0][0], atol=1e-6)
    np.testing.assert_array_equal(a.std, 0.0)


def test_via_points_and_phase_subsets(fitted):
    _, _, skill = fitted
    target = np.array([0.3, 0.05, 0.2])
    run = skill.generate(via=[(0, 0.5, target)])
    first = run.trajectory[run.phases == 0]
    # the via-point lies between two steps of the grid: within one step of the nearest
    assert np.min(np.linalg.norm(first - target, axis=1)) < np.linalg.norm(np.diff(first, axis=0), axis=1).max()
    free = skill.generate()
    assert np.min(np.linalg.norm(free.trajectory[free.phases == 0] - target, axis=1)) > 0.02
    only = skill.generate(phases=[1])
    assert set(only.phases) == {1}


def test_std_shrinks_at_a_pinned_start(fitted):
    demos, _, skill = fitted
    free, pinned = skill.generate(), skill.generate(start=demos[1][0])
    assert free.std[0].max() > 1e-3
    assert pinned.std[0].max() < 1e-6


# ------------------------------------------------------------------------ quaternions
def test_quaternions_are_unit_and_invariant_to_sign_flips():
    demos, labels = task_demos(quaternions=True)
    rng = np.random.RandomState(5)
    flipped = []
    for d in demos:
        f = d.copy()
        rows = rng.rand(len(f)) < 0.3
        f[rows, 3:] *= -1
        flipped.append(f)
    a = sp.Skill(segmenter=GivenLabels(labels), quaternion_dims=(3, 4, 5, 6)).fit(demos).generate(start=demos[0][0])
    b = sp.Skill(segmenter=GivenLabels(labels), quaternion_dims=(3, 4, 5, 6)).fit(flipped).generate(start=demos[0][0])
    np.testing.assert_allclose(a.trajectory, b.trajectory, atol=1e-8)
    np.testing.assert_allclose(np.linalg.norm(a.trajectory[:, 3:], axis=1), 1.0, atol=1e-12)
    assert np.all(a.trajectory[:, 3:] @ demos[0][0, 3:] > 0)  # the demonstrations' sign convention


def test_quaternion_chart_round_trip():
    rng = np.random.RandomState(0)
    q = Rotation.from_rotvec(rng.normal(0, 0.5, (50, 3))).as_quat()
    y = np.hstack([rng.normal(size=(50, 2)), q[:, [3, 0, 1, 2]]])
    chart = QuaternionChart.fit([y], (2, 3, 4, 5), "wxyz")
    back = chart.from_tangent(chart.to_tangent(y))
    np.testing.assert_allclose(np.abs(np.sum(back[:, 2:] * y[:, 2:], axis=1)), 1.0, atol=1e-10)
    np.testing.assert_allclose(back[:, :2], y[:, :2])


# --------------------------------------------------------------------------- contexts
def test_contexts_make_contextual_primitives():
    demos, labels, ctx = task_demos(n_demos=8, contexts=True)
    skill = sp.Skill(segmenter=GivenLabels(labels), random_state=0).fit(demos, contexts=ctx)
    assert all(isinstance(m, sp.ContextualProMP) for m in skill.context_models_)
    low, high = skill.generate(context=[-0.08]), skill.generate(context=[0.08])
    # the work position moves with the context (x = 0.4 + c)
    shift = high.trajectory[high.phases == 1, 0].mean() - low.trajectory[low.phases == 1, 0].mean()
    assert shift == pytest.approx(0.16, abs=0.04)
    with pytest.raises(ValidationError, match="context"):
        sp.Skill(segmenter=GivenLabels(labels)).fit(demos).generate(context=[0.0])


# ------------------------------------------------------------------------------ files
def test_save_load_round_trip_is_exact(tmp_path, fitted):
    demos, _, skill = fitted
    path = skill.save(tmp_path / "skill.npz")
    loaded = sp.Skill.load(path)
    for kwargs in ({"start": demos[0][0]}, {"sample": True, "random_state": 2}):
        a, b = skill.generate(**kwargs), loaded.generate(**kwargs)
        np.testing.assert_array_equal(a.trajectory, b.trajectory)
        np.testing.assert_array_equal(a.std, b.std)
    assert loaded.kinds_ == skill.kinds_ and loaded.phase_order_.order == skill.phase_order_.order


def test_save_load_with_quaternions_and_contexts(tmp_path):
    demos, labels, ctx = task_demos(n_demos=6, quaternions=True, contexts=True)
    skill = sp.Skill(segmenter=GivenLabels(labels), quaternion_dims=[3, 4, 5, 6], random_state=0).fit(demos, contexts=ctx)
    loaded = sp.Skill.load(skill.save(tmp_path / "s.npz"))
    np.testing.assert_array_equal(skill.generate(context=[0.05]).trajectory, loaded.generate(context=[0.05]).trajectory)


def test_corrupted_skill_file_is_refused(tmp_path, fitted):
    path = fitted[2].save(tmp_path / "skill.npz")
    with np.load(path) as archive:
        arrays = dict(archive)
    arrays["phase1_weight_cov"] = arrays["phase1_weight_cov"][:-1]
    np.savez(tmp_path / "bad.npz", **arrays)
    with pytest.raises(ModelFileError, match="corrupted Skill"):
        sp.Skill.load(tmp_path / "bad.npz")


# ---------------------------------------------------------------------------- errors
@pytest.mark.parametrize(
    "params, match",
    [({"quaternion_dims": (0, 1, 2)}, "quaternion_dims"), ({"quaternion_dims": (0, 1, 2, 9)}, "quaternion_dims"),
     ({"quaternion_order": "zyxw"}, "quaternion_order"), ({"rhythmic_share": 2.0}, "rhythmic_share"), ({"segmenter": "deep"}, "segmenter"),
     ({"structure": "both"}, "structure")],
)
def test_bad_parameters_are_refused(params, match):
    demos, labels = task_demos(n_demos=2)
    params.setdefault("segmenter", GivenLabels(labels))
    with pytest.raises(ValidationError, match=match):
        sp.Skill(**params).fit(demos)


def test_bad_generate_arguments_are_refused(fitted):
    _, _, skill = fitted
    with pytest.raises(ValidationError, match="start must have 3"):
        skill.generate(start=[0.0, 1.0])
    with pytest.raises(ValidationError, match="phases"):
        skill.generate(phases=[5])
    with pytest.raises(ValidationError, match="via"):
        skill.generate(via=[(0, 0.5)])
    with pytest.raises(sp.NotFittedError):
        sp.Skill().generate()


def test_default_segmenter_finds_the_task(fitted):
    pytest.importorskip("torch")
    demos, labels = task_demos()
    skill = sp.Skill(structure="phases", random_state=0).fit(demos)
    assert "rhythmic" in skill.kinds_
    run = skill.generate(start=demos[0][0])
    np.testing.assert_allclose(run.trajectory[0], demos[0][0], atol=1e-6)


def test_a_skill_learned_as_the_cli_and_batch_do_trains_quietly_unless_asked(capsys):
    pytest.importorskip("torch")
    from segpromp.batch import learn_skill

    demos, _ = task_demos()
    learn_skill(demos, None, {"seed": 0, "structure": "phases"})  # a batch task: no verbose setting
    assert capsys.readouterr().err == ""
    learn_skill(demos, None, {"seed": 0, "structure": "phases", "verbose": True})  # `segpromp skill learn`
    assert "DeepSegmenter autoencoder" in capsys.readouterr().err


# -------------------------------------------------------------------------------- CLI
def test_cli_skill_learn_generate_plot(tmp_path, capsys):
    from segpromp.io import read_trajectory, write_trajectory

    demos, _ = task_demos(n_demos=4, quaternions=True)
    files = []
    for i, d in enumerate(demos):
        files.append(str(write_trajectory(tmp_path / f"d{i}.csv", d)))
    out = tmp_path / "skill.npz"
    assert main(["skill", "learn", *files, "--method", "spectral", "--quaternion-dims", "3,4,5,6", "--out", str(out)]) == 0
    assert "task:" in capsys.readouterr().out
    start = ",".join(f"{v:.6f}" for v in demos[0][0])
    assert main(["skill", "generate", str(out), f"--start={start}", "--out", str(tmp_path / "run.csv")]) == 0
    run = read_trajectory(tmp_path / "run.csv")
    np.testing.assert_allclose(run.y[0, :3], demos[0][0, :3], atol=1e-5)
    assert main(["skill", "generate", str(out), "--sample", "--seed", "1", "--out", str(tmp_path / "run2.csv")]) == 0
    pytest.importorskip("matplotlib")
    assert main(["plot", "skill", str(out), "--out", str(tmp_path / "skill.png")]) == 0
    assert (tmp_path / "skill.png").stat().st_size > 0
    assert main(["skill", "generate", str(out), "--seed", "1", "--out", str(tmp_path / "x.csv")]) == 2


def test_runs_outside_the_order_are_shared_between_their_neighbours():
    from segpromp.skill import _phase_spans

    runs = [(0, 10, 0), (10, 14, 5), (14, 20, 1), (20, 22, 6)]
    assert _phase_spans(runs, [0, -1, 1, -1]) == [(0, 0, 12), (1, 12, 22)]
    assert _phase_spans([(0, 5, 3), (5, 9, 0)], [-1, 0]) == [(0, 0, 9)]


def test_the_start_informs_every_phase_through_the_task_distribution():
    # the retreat's end follows the start: a demonstration that starts higher ends higher
    rng = np.random.RandomState(3)
    demos, labels = [], []
    for _ in range(8):
        lift = rng.uniform(-0.1, 0.1)
        start, work, end = np.array([0.0, 0.0, 0.5 + lift]), np.array([0.4, 0.1, 0.1]), np.array([0.0, 0.2, 0.4 + lift])
        y = np.vstack([_min_jerk(start, work, 100), _min_jerk(work, end, 100)]) + rng.normal(0, 1e-4, (200, 3))
        demos.append(y)
        labels.append(np.repeat([0, 1], 100))
    skill = sp.Skill(segmenter=GivenLabels(labels), structure="phases").fit(demos)
    assert skill.task_mean_.shape == (sum(m.weight_mean_.size for m in skill.primitives_),)
    low, high = skill.generate(start=[0.0, 0.0, 0.42]), skill.generate(start=[0.0, 0.0, 0.58])
    assert high.trajectory[-1, 2] - low.trajectory[-1, 2] == pytest.approx(0.16, abs=0.03)


@settings(max_examples=20, deadline=None)
@given(st.lists(st.floats(-0.2, 0.2), min_size=6, max_size=6), st.booleans())
def test_any_start_and_goal_are_met_and_the_rollout_is_finite(fitted, offsets, sample):
    demos, _, skill = fitted
    start, goal = demos[0][0] + offsets[:3], demos[0][-1] + offsets[3:]
    run = skill.generate(start=start, goal=goal, sample=sample, random_state=0)
    assert np.all(np.isfinite(run.trajectory)) and np.all(np.isfinite(run.std))
    np.testing.assert_allclose(run.trajectory[0], start, atol=1e-6)
    np.testing.assert_allclose(run.trajectory[-1], goal, atol=1e-6)


# ------------------------------------------------------------------------- structure
def test_auto_structure_keeps_phases_that_predict_better():
    """A large oscillation in a random phase: one primitive over the whole task averages it away."""
    demos, labels = task_demos(amplitude=0.2, spread=0.0)
    skill = sp.Skill(segmenter=GivenLabels(labels), random_state=0).fit(demos)
    errors = skill.structure_errors_
    assert set(errors) == {"phases", "whole"} and errors["phases"] < errors["whole"]
    assert skill.structure_ == "phases" and skill.n_phases_ == 3


def test_auto_structure_drops_segments_the_demonstrations_do_not_share():
    """One smooth arc cut at 20 % of the way in half the demonstrations and at 80 % in the others.

    Along a straight line any chaining of pieces of it is the line; along an arc, a phase
    that is the rise in some demonstrations and the rise and most of the fall in others has
    no consistent shape.
    """
    rng = np.random.RandomState(3)
    demos, labels = [], []
    for i in range(8):
        n = 200 + rng.randint(-20, 20)
        s = _min_jerk(np.zeros(1), np.ones(1), n)[:, 0]
        arc = np.column_stack([s, (0.5 + rng.normal(0, 0.02)) * np.sin(np.pi * s)])
        demos.append(arc + rng.normal(0, 1e-3, (n, 2)))
        cut = int(n * (0.2 if i % 2 else 0.8))
        labels.append(np.repeat([0, 1], [cut, n - cut]))
    skill = sp.Skill(segmenter=GivenLabels(labels), random_state=0).fit(demos)
    assert skill.structure_ == "whole" and skill.n_phases_ == 1, skill.structure_errors_
    assert skill.phase_order_.order == (0,) and skill.instances_[0] == [(d, 0, len(y)) for d, y in enumerate(demos)]
    run = skill.generate(start=demos[0][0])
    np.testing.assert_allclose(run.trajectory[0], demos[0][0], atol=1e-6)
    forced = sp.Skill(segmenter=GivenLabels(labels), structure="phases", random_state=0).fit(demos)
    assert forced.structure_ == "phases" and forced.n_phases_ == 2 and forced.structure_errors_ is None


def test_auto_structure_has_nothing_to_choose_with_one_phase():
    """One phase spans every demonstration, whatever its state there: it is the whole structure."""
    rng = np.random.RandomState(0)
    demos = [_min_jerk(np.zeros(2), np.array([1.0, 0.5]) + rng.normal(0, 0.02, 2), 150) + rng.normal(0, 1e-3, (150, 2)) for _ in range(6)]
    one_state = [np.zeros(150, dtype=int) for _ in demos]
    assert sp.Skill(segmenter=GivenLabels(one_state), random_state=0).fit(demos).structure_errors_ is None
    other = [lab + 1 if d < 2 else lab for d, lab in enumerate(one_state)]  # two demonstrations in another state
    skill = sp.Skill(segmenter=GivenLabels(other), random_state=0).fit(demos)
    assert skill.structure_errors_ is None and skill.instances_ == [[(d, 0, 150) for d in range(6)]]


class ChosenStates(BaseSegmenter):
    """Its own choice of states (``n_states=None``) or two states: the labels given for each."""

    _requested_states = "n_states"

    def __init__(self, own=None, two=None, n_states=None):
        self.own, self.two, self.n_states = own, two, n_states

    def _fit_labels(self, recordings):
        return [np.asarray(lab) for lab in (self.own if self.n_states is None else self.two)]


@pytest.mark.parametrize("own_error, kept", [(3.0, "two_states"), (1.0, "phases")])
def test_auto_structure_weighs_two_states_against_the_segmenters_own_choice(monkeypatch, own_error, kept):
    """The segmenter's own states (four phases) against two states (three phases), then the better against one primitive."""
    demos, labels = task_demos(amplitude=0.2, spread=0.0)
    own = [np.where((lab == 1) & (np.arange(lab.size) > lab.size // 2), 3, lab) for lab in labels]  # the grating cut in two
    two = [np.where(lab == 2, 0, lab) for lab in labels]  # 0 1 0: the approach and the retreat share a state
    folds = {4: np.full(6, own_error), 3: np.full(6, 2.0), 1: np.full(6, 5.0)}  # by number of phases
    monkeypatch.setattr(sp.Skill, "_held_out_errors", lambda self, instances, *args: folds[len(instances)])
    skill = sp.Skill(segmenter=ChosenStates(own, two), random_state=0).fit(demos)
    assert skill.structure_errors_ == {"phases": own_error, "two_states": 2.0, "whole": 5.0}
    assert skill.structure_ == "phases" and skill.n_phases_ == (3 if kept == "two_states" else 4)
    assert skill.segmenter_.n_states == (2 if kept == "two_states" else None)
    np.testing.assert_array_equal(np.flatnonzero(np.diff(skill.labels_[0])), np.flatnonzero(np.diff((two if kept == "two_states" else own)[0])))
    # a number of states the user gave, or structure="phases", is used as it is
    given = sp.Skill(segmenter=ChosenStates(own, two, n_states=2), random_state=0).fit(demos)
    assert set(given.structure_errors_) == {"phases", "whole"} and given.n_phases_ == 3
    forced = sp.Skill(segmenter=ChosenStates(own, two), structure="phases", random_state=0).fit(demos)
    assert forced.structure_errors_ is None and forced.n_phases_ == 4


@pytest.mark.parametrize("phases, whole, kept", [
    ([1.0] * 6, [2.0] * 6, "phases"),  # better in every fold: p = 2⁻⁶
    ([1.0, 1.0, 1.0, 1.0, 3.0, 3.0], [2.0] * 6, "whole"),  # a lower median, but better in only 4 of 6 folds
    ([1.0] * 11 + [100.0], [2.0] * 12, "phases"),  # one fold that neither predicts is one fold, whatever its size
    ([1.0] * 4, [2.0] * 4, "whole"),  # four folds can never reach 5 %
])
def test_auto_structure_keeps_the_phases_only_when_significantly_better(monkeypatch, phases, whole, kept):
    demos, labels = task_demos(amplitude=0.2, spread=0.0)
    folds = {3: np.array(phases), 1: np.array(whole)}  # by number of phases
    monkeypatch.setattr(sp.Skill, "_held_out_errors", lambda self, instances, *args: folds[len(instances)])
    skill = sp.Skill(segmenter=GivenLabels(labels), random_state=0).fit(demos)
    assert skill.structure_errors_ == {"phases": float(np.median(phases)), "whole": float(np.median(whole))}
    assert skill.structure_ == kept, skill.structure_p_value_
    assert (skill.structure_p_value_ < sp.skill.STRUCTURE_ALPHA) == (kept == "phases")


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.integers(1, 50), st.booleans()), min_size=1, max_size=9, unique_by=lambda pair: pair[0]), st.booleans())
def test_structure_p_value_is_the_exact_signed_rank_tail(differences, one_infinite):
    """Against every sign flip of the ranks; an infinite error ranks above all finite ones."""
    from segpromp.skill import _paired_p_value

    d = np.array([size / 10.0 * (1 if positive else -1) for size, positive in differences])  # whole - phases, no ties
    whole = 10.0 + np.maximum(d, 0.0)
    phases = 10.0 + np.maximum(-d, 0.0)
    n_infinite = int(one_infinite)
    phases[:n_infinite] = np.where(d[:n_infinite] < 0, np.inf, phases[:n_infinite])
    whole[:n_infinite] = np.where(d[:n_infinite] > 0, np.inf, whole[:n_infinite])
    magnitude = np.where(np.arange(d.size) < n_infinite, 1e9 + np.abs(d), np.abs(d))  # the infinite ones: largest
    ranks = np.argsort(np.argsort(magnitude)) + 1.0
    observed = ranks[d > 0].sum()
    flips = np.array(list(itertools.product([0, 1], repeat=d.size)), dtype=float)
    exact = float(np.mean(flips @ ranks >= observed - 1e-9))
    assert _paired_p_value(phases, whole) == pytest.approx(exact, rel=1e-9, abs=1e-12)


def test_structure_survives_save_and_load(tmp_path):
    demos, labels = task_demos()
    skill = sp.Skill(segmenter=GivenLabels(labels), structure="whole").fit(demos)
    loaded = sp.Skill.load(skill.save(tmp_path / "whole.npz"))
    assert loaded.structure_ == "whole" and loaded.n_phases_ == 1
    np.testing.assert_array_equal(loaded.generate().trajectory, skill.generate().trajectory)


def test_dtw_error_is_the_dynamic_programme_and_ignores_timing():
    from segpromp._dtw import dtw_error

    rng = np.random.RandomState(0)
    a, b = rng.normal(size=(7, 2)), rng.normal(size=(5, 2))
    # brute force: every monotone path from (0, 0) to (6, 4), the one of least squared cost
    best = None
    def walk(i, j, path):
        nonlocal best
        path = path + [(i, j)]
        if (i, j) == (6, 4):
            cost = sum(((a[p] - b[q]) ** 2).sum() for p, q in path)
            if best is None or cost < best[0]:
                best = (cost, np.mean([np.linalg.norm(a[p] - b[q]) for p, q in path]))
            return
        for di, dj in ((1, 1), (1, 0), (0, 1)):
            if i + di <= 6 and j + dj <= 4:
                walk(i + di, j + dj, path)
    walk(0, 0, [])
    assert dtw_error(a, b) == pytest.approx(best[1], rel=1e-12)
    assert dtw_error(a, np.repeat(a, 3, axis=0)) == 0.0  # the same motion, three times slower
