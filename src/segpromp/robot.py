"""Execution on a simulated robot arm (pybullet): inverse kinematics, physics, whole-arm collisions, rendering.

A task-space trajectory (end-effector positions, optionally a quaternion) is followed step by
step through pybullet's damped-least-squares inverse kinematics, within the joint limits,
seeded with the previous solution and pulled towards a rest posture in the null space. The
``"kinematic"`` controller places the arm at each solution; ``"position"`` drives the joint
motors with pybullet's position control and steps the physics, so the result includes the
arm's dynamics. Every step is checked: tracking error by forward kinematics, joint limits,
joint speeds, and the distance of *every* link to every obstacle (``getClosestPoints``).

:func:`plan_around` adapts the task-space motion so the end effector clears the obstacles
(:func:`~segpromp.avoid_obstacles` in 3-D), then checks the whole arm and, where a link
still touches, raises the end effector's clearance or moves the null-space posture away,
until the execution is collision-free or :class:`~segpromp.exceptions.InfeasibleError` says
where it is not. Needs ``segpromp[sim]`` (pybullet).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._optional import require
from ._validation import check_dims, check_finite_array, check_real, check_times
from .exceptions import InfeasibleError, ValidationError

__all__ = ["ROBOTS", "Execution", "SimulatedArm", "plan_around"]


@dataclass(frozen=True)
class RobotModel:
    """A URDF from ``pybullet_data``, its end-effector link and a rest posture of its arm joints."""

    urdf: str
    end_effector: str
    rest: tuple[float, ...]


ROBOTS = {
    "kuka_iiwa": RobotModel("kuka_iiwa/model.urdf", "lbr_iiwa_link_7", (0.0, 0.6, 0.0, -1.2, 0.0, 1.2, 0.0)),
    "franka_panda": RobotModel("franka_panda/panda.urdf", "panda_grasptarget", (0.0, -0.4, 0.0, -2.2, 0.0, 1.8, 0.8)),
}

_DEFAULT_DT = 0.01  # s between steps of a trajectory given without times (100 Hz)


@dataclass
class Execution:
    """What happened when an arm followed a trajectory.

    Attributes
    ----------
    target : ndarray of shape (T, 3) or (T, 7)
        The task-space path asked for: positions (and ``xyzw`` quaternions).
    planned : ndarray of shape (T, D)
        The trajectory as executed (after :func:`plan_around`, the adapted one).
    t : ndarray of shape (T,)
        Times in seconds.
    joint_positions : ndarray of shape (T, n_joints)
    achieved : ndarray, same shape as ``target``
        End-effector poses by forward kinematics of the joint positions reached.
    tracking_error : ndarray of shape (T,)
        Position error in m.
    orientation_error : ndarray of shape (T,) or None
        Rotation angle between the asked and achieved orientation, in rad.
    limit_violation : ndarray of bool, shape (T,)
        A joint outside its limits.
    velocity_violation : ndarray of bool, shape (T,)
        A joint faster than its maximum velocity.
    min_clearance : ndarray of shape (T,)
        Smallest distance of any link to any obstacle (m; negative: penetration; inf without obstacles).
    closest_link : list of str
        The link where ``min_clearance`` is attained, per step.
    tolerance : float
        The tracking error allowed.
    """

    target: np.ndarray
    planned: np.ndarray
    t: np.ndarray
    joint_positions: np.ndarray
    achieved: np.ndarray
    tracking_error: np.ndarray
    orientation_error: np.ndarray | None
    limit_violation: np.ndarray
    velocity_violation: np.ndarray
    min_clearance: np.ndarray
    closest_link: list[str]
    tolerance: float
    arm: Any = field(default=None, repr=False)

    @property
    def reasons(self) -> list[str]:
        """Why the execution is not ok (empty when it is)."""
        out = []
        far = np.flatnonzero(self.tracking_error > self.tolerance)
        if far.size:
            out.append(f"tracking error above {self.tolerance * 1000:.1f} mm at {far.size} step(s), up to "
                       f"{self.tracking_error.max() * 1000:.1f} mm (first at step {far[0]}: unreachable or too fast)")
        for name, mask in (("joint-limit", self.limit_violation), ("joint-velocity", self.velocity_violation)):
            if mask.any():
                out.append(f"{name} violation at {int(mask.sum())} step(s) (first at step {int(np.argmax(mask))})")
        hit = np.flatnonzero(self.min_clearance < 0.0)
        if hit.size:
            worst = int(hit[np.argmin(self.min_clearance[hit])])
            links = sorted({self.closest_link[i] for i in hit})
            out.append(f"collision at {hit.size} step(s): {', '.join(links)} penetrate(s) an obstacle, "
                       f"deepest {-self.min_clearance[worst] * 1000:.1f} mm at step {worst}")
        return out

    @property
    def ok(self) -> bool:
        return not self.reasons

    def summary(self) -> dict[str, Any]:
        """Plain numbers: errors, clearance, violations, ok and reasons."""
        finite = self.min_clearance[np.isfinite(self.min_clearance)]
        return {
            "steps": int(len(self.t)),
            "ok": self.ok,
            "reasons": self.reasons,
            "median_tracking_error_m": float(np.median(self.tracking_error)),
            "max_tracking_error_m": float(self.tracking_error.max()),
            "max_orientation_error_rad": None if self.orientation_error is None else float(self.orientation_error.max()),
            "min_clearance_m": float(finite.min()) if finite.size else None,
            "closest_link": self.closest_link[int(np.argmin(self.min_clearance))] if finite.size else None,
            "joint_limit_violations": int(self.limit_violation.sum()),
            "joint_velocity_violations": int(self.velocity_violation.sum()),
        }

    def render(self, path: str | Path, every: int = 5, camera: dict[str, Any] | None = None, size: tuple[int, int] = (400, 300)) -> Path:
        """An animated GIF of the arm following the motion, the planned path drawn (TinyRenderer, no display).

        ``camera``: ``distance``, ``yaw``, ``pitch``, ``target`` (pybullet's debug-camera parameters).
        """
        from PIL import Image

        from .io import atomic_path
        from .plotting import animation_path

        path = animation_path(path)
        if self.arm is None or self.arm.client is None:
            raise ValidationError("the arm of this execution is closed: render before arm.close()")
        frames = self.arm.frames(self.joint_positions[:: max(1, int(every))], self.target[:, :3], camera, size)
        with atomic_path(path) as temporary:
            images = [Image.fromarray(f) for f in frames]
            images[0].save(temporary, format="GIF", save_all=True, append_images=images[1:], duration=80, loop=0)
        return path


class SimulatedArm:
    """A robot arm in its own headless pybullet world.

    Parameters
    ----------
    model : {"kuka_iiwa", "franka_panda"}
        The robot (URDFs shipped with ``pybullet_data``).
    base_position : sequence of 3 float
        Where the base stands, in m.
    time_step : float
        Physics time step in s.
    gui : bool
        Open pybullet's window instead of running headless.
    """

    def __init__(self, model: str = "kuka_iiwa", base_position: Any = (0.0, 0.0, 0.0), time_step: float = 1.0 / 240.0, gui: bool = False) -> None:
        if model not in ROBOTS:
            raise ValidationError(f"model must be one of {sorted(ROBOTS)}, got {model!r}")
        base = check_finite_array(base_position, "base_position", ndim=1)
        if base.shape != (3,):
            raise ValidationError(f"base_position must have 3 values, got shape {base.shape}")
        self.time_step = check_real(time_step, "time_step", minimum=0.0, strict=True)
        self.model = model
        self.p = require("pybullet", "sim", "The simulated arm")
        import pybullet_data

        p = self.p
        self.client = p.connect(p.GUI if gui else p.DIRECT)
        p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=self.client)
        p.setGravity(0, 0, -9.81, physicsClientId=self.client)
        p.setTimeStep(self.time_step, physicsClientId=self.client)
        spec = ROBOTS[model]
        self.body = p.loadURDF(spec.urdf, base.tolist(), useFixedBase=True, physicsClientId=self.client)
        infos = [p.getJointInfo(self.body, j, physicsClientId=self.client) for j in range(p.getNumJoints(self.body, physicsClientId=self.client))]
        self.link_names = [info[12].decode() for info in infos]
        self.end_effector = self.link_names.index(spec.end_effector)
        movable = [j for j, info in enumerate(infos) if info[2] in (p.JOINT_REVOLUTE, p.JOINT_PRISMATIC)]
        # the arm: the revolute joints on the chain to the end effector (a gripper's fingers stay put)
        chain = set()
        link = self.end_effector
        while link >= 0:
            chain.add(link)
            link = infos[link][16]
        self.joints = [j for j in movable if j in chain and infos[j][2] == p.JOINT_REVOLUTE]
        self._ik_index = [movable.index(j) for j in self.joints]  # positions of the arm joints in IK's output
        self._movable = movable
        self.lower = np.array([infos[j][8] for j in self.joints])
        self.upper = np.array([infos[j][9] for j in self.joints])
        self.max_velocity = np.array([infos[j][11] if infos[j][11] > 0 else np.inf for j in self.joints])
        self.rest = np.clip(np.array(spec.rest), self.lower, self.upper)
        self._obstacles: list[tuple[int, np.ndarray, float]] = []
        self.set_joints(self.rest)

    # ----------------------------------------------------------------- world
    def __enter__(self) -> "SimulatedArm":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def close(self) -> None:
        """Disconnect the pybullet client (idempotent)."""
        if self.client is not None:
            self.p.disconnect(physicsClientId=self.client)
            self.client = None

    def add_obstacle(self, center: Any, radius: float) -> None:
        """A fixed sphere (collision and visual shape)."""
        c = check_finite_array(center, "center", ndim=1)
        if c.shape != (3,):
            raise ValidationError(f"center must have 3 values (x, y, z in m), got shape {c.shape}")
        r = check_real(radius, "radius", minimum=0.0, strict=True)
        p = self.p
        shape = p.createCollisionShape(p.GEOM_SPHERE, radius=r, physicsClientId=self.client)
        visual = p.createVisualShape(p.GEOM_SPHERE, radius=r, rgbaColor=[0.9, 0.2, 0.2, 0.8], physicsClientId=self.client)
        body = p.createMultiBody(0.0, shape, visual, c.tolist(), physicsClientId=self.client)
        self._obstacles.append((body, c, r))

    def clear_obstacles(self) -> None:
        for body, _, _ in self._obstacles:
            self.p.removeBody(body, physicsClientId=self.client)
        self._obstacles = []

    @property
    def obstacles(self) -> list[tuple[np.ndarray, float]]:
        """``(center, radius)`` of every obstacle."""
        return [(c.copy(), r) for _, c, r in self._obstacles]

    # ------------------------------------------------------------ kinematics
    def set_joints(self, q: np.ndarray) -> None:
        self.p.resetJointStatesMultiDof(self.body, self.joints, [[float(v)] for v in q], physicsClientId=self.client)

    def joint_state(self) -> np.ndarray:
        return np.array([s[0] for s in self.p.getJointStates(self.body, self.joints, physicsClientId=self.client)])

    def forward(self, q: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """End-effector position and ``xyzw`` quaternion at joint positions ``q`` (default: the current ones)."""
        if q is not None:
            self.set_joints(q)
        state = self.p.getLinkState(self.body, self.end_effector, computeForwardKinematics=True, physicsClientId=self.client)
        return np.array(state[4]), np.array(state[5])

    def inverse(self, position: Any, orientation: Any = None, seed: np.ndarray | None = None, rest: np.ndarray | None = None,
                iterations: int = 1) -> np.ndarray:
        """Joint positions that put the end effector at ``position`` (and ``xyzw`` ``orientation``).

        Damped least squares within the joint limits, from ``seed`` (default: the current
        posture), with ``rest`` (default: the model's) as the null-space target; refined by
        re-solving from the last solution a few times.
        """
        p = self.p
        target = check_finite_array(position, "position", ndim=1)
        if target.shape != (3,):
            raise ValidationError(f"position must have 3 values, got shape {target.shape}")
        rest = self.rest if rest is None else rest
        lower, upper = self._full(self.lower, -1e3), self._full(self.upper, 1e3)
        ranges, rests = (upper - lower).tolist(), self._full(rest, 0.0).tolist()
        q = self.joint_state() if seed is None else np.asarray(seed, dtype=float)
        for _ in range(iterations):
            self.set_joints(q)
            kwargs = {"lowerLimits": lower.tolist(), "upperLimits": upper.tolist(), "jointRanges": ranges, "restPoses": rests,
                      "maxNumIterations": 20, "residualThreshold": 1e-4, "physicsClientId": self.client}
            if orientation is None:
                solution = p.calculateInverseKinematics(self.body, self.end_effector, target.tolist(), **kwargs)
            else:
                solution = p.calculateInverseKinematics(self.body, self.end_effector, target.tolist(), list(orientation), **kwargs)
            q = np.clip(np.array(solution)[self._ik_index], self.lower, self.upper)
            self.set_joints(q)
            if np.linalg.norm(self.forward()[0] - target) < 1e-5:
                break
        return self._refine(q, target, orientation)

    def _refine(self, q: np.ndarray, target: np.ndarray, orientation: Any, steps: int = 5) -> np.ndarray:
        """Damped Gauss-Newton steps on the task-space error, within the joint limits.

        pybullet's null-space IK trades some accuracy for the rest posture; these steps
        remove the remaining error (to well under a millimetre wherever the pose is reachable).
        """
        p = self.p
        for _ in range(steps):
            position, quat = self.forward(q)
            error = target - position
            if orientation is not None:
                rotation = p.getDifferenceQuaternion(quat.tolist(), list(orientation))
                angle = 2.0 * np.arccos(np.clip(rotation[3], -1.0, 1.0))
                axis = np.array(rotation[:3])
                norm = np.linalg.norm(axis)
                rotvec = axis / norm * (angle if angle <= np.pi else angle - 2.0 * np.pi) if norm > 1e-12 else np.zeros(3)
                error = np.concatenate([error, rotvec])
            if np.linalg.norm(error[:3]) < 1e-6 and (orientation is None or np.linalg.norm(error[3:]) < 1e-5):
                break
            jacobian = self._task_jacobian(q, orientation is not None)
            damping = 1e-4
            step = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + damping * np.eye(jacobian.shape[0]), error)
            q = np.clip(q + step, self.lower, self.upper)
        self.set_joints(q)
        return q

    def _jacobian(self, q: np.ndarray, link: int, point: Any = (0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
        """Linear and angular Jacobians ``(3, n_joints)`` of a point (in ``link``'s frame) over the arm joints."""
        full = self._full(q, 0.0).tolist()
        zeros = [0.0] * len(full)
        linear, angular = self.p.calculateJacobian(self.body, link, list(point), full, zeros, zeros, physicsClientId=self.client)
        return np.array(linear)[:, self._ik_index], np.array(angular)[:, self._ik_index]

    def _task_jacobian(self, q: np.ndarray, orientation: bool) -> np.ndarray:
        """The end effector's position Jacobian, with its angular one below when the orientation is tracked."""
        linear, angular = self._jacobian(q, self.end_effector)
        return np.vstack([linear, angular]) if orientation else linear

    def _closest_contact(self, distance: float, links_only: bool = False) -> tuple[Any, np.ndarray, float] | None:
        """The closest point pair between the arm and any obstacle within ``distance``: ``(point, center, radius)``, or None.

        ``point`` is pybullet's ``getClosestPoints`` record (link index ``[3]``, the point on the
        arm ``[5]``, the normal from the obstacle ``[7]``, the distance ``[8]``); ``links_only``
        leaves out the base.
        """
        best = None
        for body, center, radius in self._obstacles:
            for point in self.p.getClosestPoints(self.body, body, distance=distance, physicsClientId=self.client):
                if (point[3] >= 0 or not links_only) and (best is None or point[8] < best[0][8]):
                    best = (point, center, radius)
        return best

    def _full(self, values: np.ndarray, fill: float) -> np.ndarray:
        """Values of the arm joints spread over all movable joints (IK's ordering)."""
        out = np.full(len(self._movable), fill)
        out[self._ik_index] = values
        return out

    def _push_links(self, q: np.ndarray, target: np.ndarray, orientation: Any, safety: float, limit: np.ndarray, steps: int = 6) -> np.ndarray:
        """Move the arm in the null space of the end-effector task until every link keeps ``safety`` from the obstacles.

        The closest link point's distance ``d`` has the gradient ``nᵀ J_point`` (``n``: the contact
        normal, from the obstacle to the link); each step solves the linearised ``d = safety``
        with the motion projected on ``I - J⁺J`` of the end-effector Jacobian, so the task is
        kept (and re-tightened by :meth:`_refine`). No joint moves more than ``limit`` (rad) in
        all, so the push never outruns the joints' speed limits.
        """
        p = self.p
        start = q.copy()
        for _ in range(steps):
            contact = self._closest_contact(safety, links_only=True)
            if contact is None or contact[0][8] >= safety or contact[0][3] >= self.joints[-1]:
                break  # clear, or the tool itself: only moving the end effector moves it (plan_around does)
            best, link = contact[0], contact[0][3]
            state = p.getLinkState(self.body, link, computeForwardKinematics=True, physicsClientId=self.client)
            rotation = np.array(p.getMatrixFromQuaternion(state[5])).reshape(3, 3)
            local = rotation.T @ (np.array(best[5]) - np.array(state[4]))
            gradient = np.array(best[7]) @ self._jacobian(q, link, local)[0]
            task = self._task_jacobian(q, orientation is not None)
            null = np.eye(len(q)) - np.linalg.pinv(task, rcond=1e-6) @ task
            direction = null @ gradient
            gain = float(gradient @ direction)
            if gain < 1e-9:  # no null-space motion moves this link away
                break
            q = np.clip(q + direction * (safety - best[8]) / gain, np.maximum(self.lower, start - limit), np.minimum(self.upper, start + limit))
            q = self._refine(q, target, orientation)
        return q

    def moves_with_end_effector(self, link: str) -> bool:
        """Whether ``link`` is rigidly attached to the end effector (after the last arm joint: flange, hand, fingers)."""
        return link in self.link_names and self.link_names.index(link) >= self.joints[-1]

    def contact_offset_obstacle(self, q: np.ndarray) -> tuple[np.ndarray, float]:
        """The obstacle a link touches at posture ``q``, as the end effector sees it.

        A link point ``p_link = p_ee + o`` clears an obstacle ``(c, r)`` exactly when the end
        effector clears ``(c - o, r)`` (for the arm in that posture): that sphere, for the
        closest contact, is returned.
        """
        self.set_joints(q)
        point, center, radius = self._closest_contact(10.0)
        return center - (np.array(point[5]) - self.forward()[0]), radius

    def clearance(self) -> tuple[float, str]:
        """Smallest distance of any link of the arm to any obstacle at the current posture, and that link."""
        contact = self._closest_contact(10.0)
        if contact is None:
            return np.inf, ""
        point = contact[0]
        return float(point[8]), self.link_names[point[3]] if point[3] >= 0 else "base"

    # -------------------------------------------------------------- execution
    def execute(
        self,
        trajectory: Any,
        t: Any = None,
        position_dims: Any = (0, 1, 2),
        quaternion_dims: Any = None,
        controller: str = "kinematic",
        tolerance: float = 0.01,
        rest: Any = None,
        safety: float | None = None,
    ) -> Execution:
        """Follow a task-space trajectory and check every step.

        Parameters
        ----------
        trajectory : array-like of shape (T, D)
            Positions in m in ``position_dims`` (and a unit quaternion, ``xyzw``, in ``quaternion_dims``).
        t : array-like of shape (T,), optional
            Times in s (default: 100 Hz).
        position_dims : sequence of 3 int
        quaternion_dims : sequence of 4 int, optional
            Also track the orientation.
        controller : {"kinematic", "position"}
            Place the arm at each IK solution, or drive the motors (position control) through the physics.
        tolerance : float
            Tracking error in m above which the execution is not ok.
        rest : array-like of shape (n_joints,), optional
            Null-space rest posture (default: the model's).
        safety : float, optional
            Keep every link this far from the obstacles by null-space motion (the end
            effector's task is kept); None: no such motion.

        Returns
        -------
        Execution
        """
        y = check_finite_array(trajectory, "trajectory", ndim=2)
        if y.shape[0] < 1:
            raise ValidationError("trajectory must have at least one step")
        pos_dims = _dims(position_dims, 3, y.shape[1], "position_dims")
        quat_dims = None if quaternion_dims is None else _dims(quaternion_dims, 4, y.shape[1], "quaternion_dims")
        if controller not in ("kinematic", "position"):
            raise ValidationError(f"controller must be 'kinematic' or 'position', got {controller!r}")
        tolerance = check_real(tolerance, "tolerance", minimum=0.0, strict=True)
        if safety is not None:
            safety = check_real(safety, "safety", minimum=0.0)
        times = np.arange(y.shape[0]) * _DEFAULT_DT if t is None else check_times(t, y.shape[0]) if y.shape[0] > 1 else np.zeros(1)
        rest_q = self.rest if rest is None else np.clip(check_finite_array(rest, "rest", ndim=1), self.lower, self.upper)
        target = y[:, pos_dims]
        orient = None
        if quat_dims is not None:
            orient = y[:, quat_dims] / np.linalg.norm(y[:, quat_dims], axis=1, keepdims=True)
        p = self.p
        n = y.shape[0]
        joints = np.empty((n, len(self.joints)))
        achieved_pos, achieved_quat = np.empty((n, 3)), np.empty((n, 4))
        clearance, links = np.full(n, np.inf), [""] * n
        q = self.inverse(target[0], None if orient is None else orient[0], seed=rest_q, rest=rest_q, iterations=20)
        self.set_joints(q)
        previous_goal = q
        for i in range(n):
            goal = self.inverse(target[i], None if orient is None else orient[i], seed=previous_goal, rest=rest_q)
            if safety is not None and self._obstacles:
                dt = times[i] - times[i - 1] if i else _DEFAULT_DT
                goal = self._push_links(goal, target[i], None if orient is None else orient[i], safety, 0.5 * self.max_velocity * dt)
                if i:  # the push is ours: it must not outrun the joints (a shortfall shows as tracking error)
                    goal = np.clip(goal, previous_goal - 0.9 * self.max_velocity * dt, previous_goal + 0.9 * self.max_velocity * dt)
            if controller == "kinematic":
                q = goal
                self.set_joints(q)
            else:
                self.set_joints(q)
                steps = max(1, int(round((times[i] - times[i - 1]) / self.time_step))) if i else 1
                dt = times[i] - times[i - 1] if i else self.time_step
                # the motion's own joint velocity as feed-forward: position control alone lags a moving target
                p.setJointMotorControlArray(self.body, self.joints, p.POSITION_CONTROL, targetPositions=goal.tolist(),
                                            targetVelocities=((goal - previous_goal) / dt).tolist(), forces=[500.0] * len(self.joints),
                                            positionGains=[0.5] * len(self.joints), velocityGains=[1.0] * len(self.joints),
                                            physicsClientId=self.client)
                for _ in range(steps):
                    p.stepSimulation(physicsClientId=self.client)
                q = self.joint_state()
            previous_goal = goal
            joints[i] = q
            achieved_pos[i], achieved_quat[i] = self.forward()
            clearance[i], links[i] = self.clearance()
        error = np.linalg.norm(achieved_pos - target, axis=1)
        orientation_error = None
        if orient is not None:
            orientation_error = 2.0 * np.arccos(np.clip(np.abs(np.sum(achieved_quat * orient, axis=1)), 0.0, 1.0))
        limits = np.any((joints < self.lower - 1e-6) | (joints > self.upper + 1e-6), axis=1)
        speed = np.vstack([np.zeros((1, len(self.joints))), np.abs(np.diff(joints, axis=0)) / np.maximum(np.diff(times), 1e-12)[:, None]])
        achieved = achieved_pos if orient is None else np.hstack([achieved_pos, achieved_quat])
        return Execution(
            target=target if orient is None else np.hstack([target, orient]), planned=y.copy(), t=times, joint_positions=joints,
            achieved=achieved, tracking_error=error, orientation_error=orientation_error, limit_violation=limits,
            velocity_violation=np.any(speed > self.max_velocity, axis=1), min_clearance=clearance, closest_link=links,
            tolerance=tolerance, arm=self,
        )

    def frames(self, joints: np.ndarray, path: np.ndarray, camera: dict[str, Any] | None, size: tuple[int, int]) -> list[np.ndarray]:
        """RGB images of the arm at each row of ``joints``, the path drawn as a line (TinyRenderer)."""
        p = self.p
        base = np.array(p.getBasePositionAndOrientation(self.body, physicsClientId=self.client)[0])
        centre = 0.5 * (base + path.mean(axis=0)) + [0.0, 0.0, 0.2]  # frame the arm and the path together
        reach = float(np.max(np.linalg.norm(path - centre, axis=1)))
        settings = {"distance": max(1.0, 2.2 * reach), "yaw": 50.0, "pitch": -25.0, "target": centre.tolist(), **(camera or {})}
        view = p.computeViewMatrixFromYawPitchRoll(settings["target"], settings["distance"], settings["yaw"], settings["pitch"], 0, 2,
                                                   physicsClientId=self.client)
        projection = p.computeProjectionMatrixFOV(60, size[0] / size[1], 0.05, 10.0, physicsClientId=self.client)
        markers = []
        for point in path[:: max(1, len(path) // 60)]:  # the planned path as small green dots
            shape = p.createVisualShape(p.GEOM_SPHERE, radius=0.006, rgbaColor=[0.1, 0.7, 0.2, 1.0], physicsClientId=self.client)
            markers.append(p.createMultiBody(0.0, -1, shape, point.tolist(), physicsClientId=self.client))
        images = []
        try:
            for q in joints:
                self.set_joints(q)
                _, _, rgba, _, _ = p.getCameraImage(size[0], size[1], view, projection, renderer=p.ER_TINY_RENDERER, physicsClientId=self.client)
                images.append(np.reshape(np.asarray(rgba, dtype=np.uint8), (size[1], size[0], 4))[:, :, :3])
        finally:
            for body in markers:
                p.removeBody(body, physicsClientId=self.client)
        return images


def _dims(dims: Any, count: int, n_dims: int, name: str) -> list[int]:
    """``count`` distinct column indices below ``n_dims`` (:func:`~segpromp._validation.check_dims`)."""
    try:
        columns = check_dims(dims, n_dims, name)
    except TypeError:
        raise ValidationError(f"{name} must be {count} column indices, got {dims!r}") from None
    if columns.size != count:
        raise ValidationError(f"{name} must be {count} distinct column indices below {n_dims} (the trajectory's columns), got {dims!r}")
    return columns.tolist()


def _as_promp(source: Any, position_dims: Any) -> tuple[Any, np.ndarray, np.ndarray | None]:
    """A ProMP over the three position columns, the trajectory it stands for, and its times.

    A ProMP source gives its marginal over the positions and its mean as the trajectory. A
    trajectory (or a rollout) is fitted with a ProMP of ``min(50, T)`` bases whose weights are
    independent and equally free, pinned at its first and last position: it only has to carry
    the *deformation* (the avoidance moves the path by the change of this model's mean).
    """
    from .promp import ProMP
    from .skill import SkillRollout

    times = None
    if isinstance(source, ProMP):
        trajectory = source.mean(None)
        dims = _dims(position_dims, 3, trajectory.shape[1], "position_dims")
        k = source.basis_.n_basis
        index = np.concatenate([np.arange(d * k, (d + 1) * k) for d in dims])
        marginal = ProMP(n_basis=k, width=source.width, normalized=source.normalized).fit(trajectory[:, dims])
        return marginal.with_distribution(source.weight_mean_[index], source.weight_cov_[np.ix_(index, index)]), trajectory, times
    if isinstance(source, SkillRollout):
        trajectory, times = source.trajectory, source.t
    else:
        trajectory = check_finite_array(source, "source", ndim=2)
    dims = _dims(position_dims, 3, trajectory.shape[1], "position_dims")
    model = ProMP(n_basis=int(min(50, trajectory.shape[0]))).fit(trajectory[:, dims])
    # Isotropic weights: the least change in weight space is the least deformation, in any
    # direction (a constant coordinate must be as free to move as a moving one); the scale is
    # immaterial to the avoidance, which minimises the Mahalanobis distance.
    scale = max(float(trajectory[:, dims].var(axis=0).mean()), 1e-6 * float(np.mean(trajectory[:, dims] ** 2)), np.finfo(float).tiny)
    model = model.with_distribution(model.weight_mean_, scale * np.eye(model.weight_mean_.shape[0]))
    # the motion still starts and ends where it was asked to
    ends = np.array([0.0, 1.0])
    return model.condition(ends, model.mean(ends)), trajectory, times


def plan_around(arm: SimulatedArm, source: Any, margin: float = 0.02, position_dims: Any = (0, 1, 2), quaternion_dims: Any = None,
                controller: str = "kinematic", max_attempts: int = 6) -> Execution:
    """Adapt a motion so that the whole arm clears the arm's obstacles, and check it in simulation.

    The task-space primitive over the positions (``source``: a ProMP, a
    :class:`~segpromp.skill.SkillRollout` or a ``(T, D)`` trajectory, fitted then with one
    demonstration's ProMP) is moved by :func:`~segpromp.avoid_obstacles`; the path
    executed is the source's path plus the change of that primitive's mean, so what the
    obstacles do not touch stays exactly as asked. The arm follows it with its links kept
    ``margin`` from the obstacles by null-space motion (``execute(safety=margin)``). The execution is then checked: the end
    effector must keep ``radius + margin`` and no link may touch. Where either fails, the end
    effector's clearance grows by the shortfall, or by the depth of the contact where the
    touching link moves with the end effector (flange, hand, fingers); where another link
    touches, the end effector is also kept, over that stretch of the motion (``avoid_obstacles(windows=...)``), from the
    obstacle as that link sees it: the obstacle shifted by the offset from the end effector to
    the link's contact point (:meth:`SimulatedArm.contact_offset_obstacle`). Then the check runs
    again, at most ``max_attempts`` times.

    Returns
    -------
    Execution
        A collision-free execution; ``planned`` is the adapted task-space path.

    Raises
    ------
    InfeasibleError
        If the obstacles cannot be cleared: the message names the phase and the link.
    """
    from .adapt import avoid_obstacles

    margin = check_real(margin, "margin", minimum=0.0)
    model, trajectory, times = _as_promp(source, position_dims)
    pos_dims = _dims(position_dims, 3, trajectory.shape[1], "position_dims")
    if not arm.obstacles:
        return arm.execute(trajectory, times, pos_dims, quaternion_dims, controller)
    centers = np.array([c for c, _ in arm.obstacles])
    radii = np.array([r for _, r in arm.obstacles])
    z = np.linspace(0.0, 1.0, trajectory.shape[0])
    base = model.mean(z)
    extra = 0.0
    real = len(radii)
    windows = [(0.0, 1.0)] * real
    where, worst = "", 0
    for _ in range(max_attempts):
        try:
            adapted = avoid_obstacles(model, centers, radii, margin=margin + extra, z=z, max_iter=300, windows=windows)
        except InfeasibleError as exc:
            raise InfeasibleError(f"the end effector cannot keep {margin + extra:.3f} m from the obstacles: {exc}") from exc
        planned = trajectory.copy()
        planned[:, pos_dims] += adapted.mean(z) - base
        execution = arm.execute(planned, times, pos_dims, quaternion_dims, controller, safety=margin)
        end_clear = np.min(np.linalg.norm(execution.achieved[:, None, :3] - centers[None, :real], axis=2) - radii[None, :real], axis=1)
        short = margin - end_clear.min()
        touching = np.flatnonzero(execution.min_clearance < 0.0)
        if touching.size == 0 and short <= 1e-4:
            if not execution.ok:
                raise InfeasibleError(f"the path around the obstacles is clear but cannot be executed: {'; '.join(execution.reasons)}")
            return execution
        if touching.size:
            worst = int(touching[np.argmin(execution.min_clearance[touching])])
            # the end effector must clear the obstacle as that link sees it, where it touched
            low, high = worst, worst
            while low > 0 and execution.min_clearance[low - 1] < margin:
                low -= 1
            while high < len(z) - 1 and execution.min_clearance[high + 1] < margin:
                high += 1
            pad = high - low + 1
            if arm.moves_with_end_effector(execution.closest_link[worst]):
                extra += -execution.min_clearance[worst] + 0.5 * margin  # the tool's point already keeps the margin itself
            else:
                center, radius = arm.contact_offset_obstacle(execution.joint_positions[worst])
                centers, radii = np.vstack([centers, center]), np.append(radii, radius)
                windows.append((z[max(0, low - pad)], z[min(len(z) - 1, high + pad)]))
            where = f"link {execution.closest_link[worst]} penetrates an obstacle by {-execution.min_clearance[worst] * 1000:.1f} mm"
        else:
            worst = int(np.argmin(end_clear))
            extra += short
            where = f"the end effector keeps only {end_clear[worst] * 1000:.1f} mm"
    raise InfeasibleError(f"{where} at phase z = {worst / max(len(z) - 1, 1):.3f} (step {worst}) after {max_attempts} attempts")
