"""Cartesian IK for the iCub right arm: end-effector pose target -> torso pitch/yaw + 7 arm joint targets.

Built on ``mink`` (differential IK on a MuJoCo model, joint limits as QP constraints, daqp solver). The IK runs on
its own 9-dof kinematic model of the same robot (torso_roll removed, as the reference's iKin chain blocks it; torso
pitch capped at 0.5 rad), so the simulation's fingers and object never enter the QP. Each solve is warm-started from
the previous solution. Failure = position residual >= 3 cm (orientation is not part of the test, as in iKin).
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from envs import constants as C
from envs.robot.hand import EEF_POS, EEF_QUAT
from envs.robot.icub import load_icub_upper_body


READY_POSTURE = np.array([0.3, 0.0, -0.8, 0.4, 0.3, 1.0, -0.3, 0.0, 0.0])
"""A reaching posture over the table (torso pitch/yaw + 7 arm joints), the IK's fallback start."""


@dataclass
class IKResult:
    """Joint targets (order ``constants.IK_JOINTS``), position residual [m], orientation residual [rad], success."""

    qpos: np.ndarray
    position_error: float
    orientation_error: float
    success: bool
    iterations: int


def _ik_model() -> mujoco.MjModel:
    spec = load_icub_upper_body()
    for name in ("torso_roll", *C.NECK_JOINTS):
        spec.delete(spec.joint(name))
    spec.joint("torso_pitch").range = [C.JOINT_RANGE["torso_pitch"][0], C.IK_TORSO_PITCH_MAX]
    hand = spec.body("r_hand")
    eef = spec.body(C.EEF_BODY) or hand.add_body(name=C.EEF_BODY)
    eef.pos, eef.quat = list(EEF_POS), list(EEF_QUAT)
    eef.add_site(name=C.EEF_SITE)
    model = spec.compile()
    names = tuple(model.joint(i).name for i in range(model.njnt))
    if names != C.IK_JOINTS:
        raise RuntimeError(f"IK model joints {names} differ from {C.IK_JOINTS}")
    return model


class ArmIK:
    """Differential IK with warm start. ``solve`` for per-step tracking, ``solve_reset`` for long moves."""

    def __init__(self, *, position_cost: float = 1.0, orientation_cost: float = 0.5, tol_pos: float = 5e-4,
                 tol_rot: float = 5e-3, step_iterations: int = 10, reset_iterations: int = 300) -> None:
        self.model = _ik_model()
        self.configuration = mink.Configuration(self.model)
        self.task = mink.FrameTask(C.EEF_SITE, "site", position_cost=position_cost,
                                   orientation_cost=orientation_cost, lm_damping=1e-3)
        self.posture = mink.PostureTask(self.model, cost=np.array([1e-2, 1e-2] + [1e-4] * 7))
        self.limits = [mink.ConfigurationLimit(self.model)]
        self.tol_pos, self.tol_rot = tol_pos, tol_rot
        self.step_iterations, self.reset_iterations = step_iterations, reset_iterations
        self._site = self.model.site(C.EEF_SITE).id

    def set_qpos(self, qpos: np.ndarray) -> None:
        """Warm-start from these 9 joint values (e.g. the measured arm configuration)."""
        self.configuration.update(np.asarray(qpos, dtype=np.float64).copy())

    @property
    def qpos(self) -> np.ndarray:
        return self.configuration.q.copy()

    def forward(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """End-effector position and rotation matrix for 9 joint values (does not move the warm start)."""
        data = mujoco.MjData(self.model)
        data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, data)
        return data.site_xpos[self._site].copy(), data.site_xmat[self._site].reshape(3, 3).copy()

    def _iterate(self, pos: np.ndarray, rot: np.ndarray, iterations: int, tasks: list) -> IKResult:
        target = mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(rot), np.asarray(pos, dtype=np.float64))
        self.task.set_target(target)
        cfg = self.configuration
        it = 0
        for it in range(1, iterations + 1):  # noqa: B007 - reported
            vel = mink.solve_ik(cfg, tasks, 1.0, solver="daqp", damping=1e-4, limits=self.limits)
            cfg.integrate_inplace(vel, 1.0)
            err = self.task.compute_error(cfg)
            if np.linalg.norm(err[:3]) < self.tol_pos and np.linalg.norm(err[3:]) < self.tol_rot:
                break
        site_pos = cfg.data.site_xpos[self._site]
        site_rot = cfg.data.site_xmat[self._site].reshape(3, 3)
        pos_err = float(np.linalg.norm(site_pos - pos))
        cos = np.clip((np.trace(rot @ site_rot.T) - 1.0) / 2.0, -1.0, 1.0)
        return IKResult(cfg.q.copy(), pos_err, float(np.arccos(cos)), pos_err < C.IK_FAILURE_RESIDUAL, it)

    def solve(self, pos: np.ndarray, rot: np.ndarray) -> IKResult:
        """Track a target pose from the previous solution (few iterations; the target moves <= 2 mm per step)."""
        self.posture.set_target(self.configuration.q)
        return self._iterate(pos, rot, self.step_iterations, [self.task, self.posture])

    def solve_reset(self, pos: np.ndarray, rot: np.ndarray) -> IKResult:
        """Reach a distant target, regularising the torso towards upright (the reference's "reset mode").

        Differential IK from the initial arm posture can stall in a local minimum at the joint limits, so a second
        start from a reaching posture over the table is tried when the first misses by more than 5 mm; the better
        of the two is kept.
        """
        start = self.configuration.q.copy()
        self.posture.set_target(np.zeros(self.model.nq))
        best = self._iterate(pos, rot, self.reset_iterations, [self.task, self.posture])
        if best.position_error > 0.005:
            self.set_qpos(READY_POSTURE)
            other = self._iterate(pos, rot, self.reset_iterations, [self.task, self.posture])
            if other.position_error < best.position_error:
                return other
            self.set_qpos(start)
            best = self._iterate(pos, rot, self.reset_iterations, [self.task, self.posture])
        return best
