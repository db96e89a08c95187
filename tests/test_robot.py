"""The simulated arm: IK, execution checks, whole-arm collisions, plan_around, rendering, CLI."""

from __future__ import annotations

import numpy as np
import pytest

import segpromp as sp

pytest.importorskip("pybullet")

from segpromp.cli import main  # noqa: E402
from segpromp.robot import SimulatedArm, plan_around  # noqa: E402

MODELS = ["kuka_iiwa", "franka_panda"]


def line(a, b, n=150):
    s = np.linspace(0.0, 1.0, n)[:, None]
    return np.asarray(a) + (np.asarray(b) - np.asarray(a)) * (3 * s**2 - 2 * s**3)


@pytest.fixture(params=MODELS)
def arm(request):
    with SimulatedArm(request.param) as arm:
        yield arm


def test_ik_round_trip_on_reachable_poses(arm):
    rng = np.random.RandomState(0)
    for _ in range(5):
        q = arm.rest + rng.uniform(-0.4, 0.4, len(arm.joints))
        q = np.clip(q, arm.lower, arm.upper)
        position, quat = arm.forward(q)
        solved = arm.inverse(position, quat, seed=arm.rest)
        reached, reached_quat = arm.forward(solved)
        assert np.linalg.norm(reached - position) < 1e-5
        assert abs(abs(float(reached_quat @ quat)) - 1.0) < 1e-6
        assert np.all(solved >= arm.lower - 1e-9) and np.all(solved <= arm.upper + 1e-9)


def test_kinematic_and_position_controllers_track_a_smooth_path(arm):
    path = line([0.45, -0.2, 0.5], [0.45, 0.2, 0.4])
    kinematic = arm.execute(path)
    assert kinematic.ok, kinematic.reasons
    assert kinematic.tracking_error.max() < 1e-4
    position = arm.execute(path, controller="position")
    assert np.median(position.tracking_error) < 0.01
    assert kinematic.joint_positions.shape == (len(path), len(arm.joints))
    assert np.all(np.isinf(kinematic.min_clearance))  # no obstacle


def test_a_path_through_an_obstacle_reports_the_collision_and_its_link(arm):
    path = line([0.45, -0.2, 0.45], [0.45, 0.2, 0.45])
    arm.add_obstacle([0.45, 0.0, 0.45], 0.05)
    execution = arm.execute(path)
    assert not execution.ok
    assert any("collision" in r for r in execution.reasons)
    hit = execution.min_clearance < 0
    assert hit.any() and all(execution.closest_link[i] in arm.link_names for i in np.flatnonzero(hit))


def test_plan_around_clears_the_whole_arm(arm):
    path = line([0.45, -0.2, 0.45], [0.45, 0.2, 0.45], n=400)  # 4 s at 100 Hz: within the joints' speeds
    center, radius, margin = np.array([0.40, 0.0, 0.45]), 0.04, 0.02
    arm.add_obstacle(center, radius)
    assert not arm.execute(path).ok
    execution = plan_around(arm, path, margin=margin)
    assert execution.ok, execution.reasons
    assert np.all(execution.min_clearance >= 0.0)
    assert np.min(np.linalg.norm(execution.achieved[:, :3] - center, axis=1)) >= radius + margin - 1e-3
    assert not np.allclose(execution.planned, path)  # the path was adapted
    np.testing.assert_allclose(execution.planned[[0, -1]], path[[0, -1]], atol=1e-6)  # it starts and ends as asked


def test_plan_around_through_the_centre_clears_or_says_where_it_cannot(arm):
    path = line([0.45, -0.2, 0.45], [0.45, 0.2, 0.45], n=400)
    arm.add_obstacle([0.45, 0.0, 0.45], 0.05)
    try:
        execution = plan_around(arm, path, margin=0.02)
    except sp.InfeasibleError as exc:
        assert "phase z =" in str(exc) or "end effector" in str(exc)
    else:
        assert execution.ok and np.all(execution.min_clearance >= 0.0)


def test_plan_around_raises_when_the_obstacle_holds_the_start():
    with SimulatedArm("kuka_iiwa") as arm:
        path = line([0.45, -0.2, 0.45], [0.45, 0.2, 0.45])
        arm.add_obstacle([0.45, -0.2, 0.45], 0.05)  # the path starts inside it, pinned there
        with pytest.raises(sp.InfeasibleError):
            plan_around(arm, path, margin=0.02)


def test_plan_around_takes_a_promp_and_a_skill_rollout():
    demos = [line([0.45, -0.2, 0.45], [0.45, 0.2, 0.45 + 0.01 * i], n=400) for i in range(4)]
    with SimulatedArm("franka_panda") as arm:
        arm.add_obstacle([0.40, 0.0, 0.45], 0.04)
        execution = plan_around(arm, sp.ProMP(n_basis=15).fit(demos), margin=0.02)
        assert execution.ok and execution.planned.shape == (100, 3)  # the ProMP's default 100 steps


def test_render_writes_frames(tmp_path):
    from PIL import Image

    with SimulatedArm("kuka_iiwa") as arm:
        arm.add_obstacle([0.45, 0.3, 0.4], 0.05)
        execution = arm.execute(line([0.45, -0.2, 0.5], [0.45, 0.2, 0.4], n=40))
        path = execution.render(tmp_path / "run.gif", every=10, size=(80, 60))
    with Image.open(path) as gif:
        assert gif.n_frames == 4
    with pytest.raises(sp.ValidationError, match="arm of this execution is closed"):
        execution.render(tmp_path / "again.gif")


def test_unreachable_steps_are_reported_not_raised():
    with SimulatedArm("kuka_iiwa") as arm:
        path = line([0.45, 0.0, 0.5], [3.0, 0.0, 0.5], n=60)
        execution = arm.execute(path)
    assert not execution.ok
    assert "tracking error" in execution.reasons[0]
    assert execution.tracking_error[0] < 1e-4 and execution.tracking_error[-1] > 1.0


@pytest.mark.parametrize(
    "kwargs, match",
    [({"trajectory": np.full((5, 3), np.nan)}, "finite|NaN"), ({"trajectory": np.zeros((5, 2))}, "position_dims"),
     ({"trajectory": np.zeros((5, 3)), "controller": "torque"}, "controller"),
     ({"trajectory": np.zeros((5, 7)), "quaternion_dims": (3, 4, 5)}, "quaternion_dims")],
)
def test_bad_execute_inputs_are_refused(kwargs, match):
    with SimulatedArm("kuka_iiwa") as arm:
        with pytest.raises(sp.ValidationError, match=match):
            arm.execute(**kwargs)


def test_unknown_robot_and_bad_obstacle_are_refused():
    with pytest.raises(sp.ValidationError, match="model must be one of"):
        SimulatedArm("ur5")
    with SimulatedArm() as arm:
        with pytest.raises(sp.ValidationError, match="radius"):
            arm.add_obstacle([0, 0, 0], -1.0)


def test_cli_execute(tmp_path, capsys):
    path = sp.io.write_trajectory(tmp_path / "path.csv", line([0.45, -0.2, 0.45], [0.45, 0.2, 0.45], n=400))
    assert main(["execute", str(path), "--obstacle", "0.45,0,0.45,0.05", "--out", str(tmp_path / "e.json")]) == 2
    assert "collision" in capsys.readouterr().err
    assert main(["execute", str(path), "--robot", "franka_panda", "--obstacle", "0.40,0,0.45,0.04", "--avoid", "--out", str(tmp_path / "e.json")]) == 0
    assert main(["execute", str(path), "--obstacle", "0.45,0,0.45"]) == 2
