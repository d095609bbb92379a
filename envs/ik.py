"""Cartesian IK for the iCub right arm: end-effector pose target -> torso pitch/yaw + 7 arm joint targets.

Built on ``mink`` (differential IK on a MuJoCo model, joint limits as QP constraints, daqp solver), on the IK's own
9-dof model of the robot (``envs.ik_chain``). Each solve is warm-started from the previous solution. Failure =
position residual >= 3 cm (orientation is not part of the test, as in iKin).

Per-step tracking (``solve``) is a few damped-least-squares iterations; only when they leave more than 2 mm (a target
beyond reach or against the joint limits) mink's QP takes over. That QP runs only while it gains >= 0.1 mm per
iteration and keeps its best iterate, except before declaring a failure, where it gets the full schedule (30
iterations, stopped after 20 without gain). ``ArmIK.stats`` counts solves, fallbacks, QP iterations and failures.

The QP iterations go through ``envs.ik_qp.QPStep``, a bit-identical transcription of ``mink.solve_ik`` for this one
problem (~3x cheaper per iteration; the reachability checks of a reset run ~200 of them); ``ArmIK.fast_qp = False``
calls mink instead.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, replace

import mink
import mujoco
import numpy as np

from envs import constants as C
from envs.ik_chain import ik_model
from envs.ik_qp import QPStep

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
    fallback: bool = False
    """``solve`` only: the step needed mink's QP (its result may still be the DLS one, if that was better)."""


@dataclass
class IKStats:
    """Counters of the per-step ``ArmIK.solve`` (and of ``solve_reset``) since the last ``reset``."""

    solves: int = 0
    """Per-step ``solve`` calls."""
    fallbacks: int = 0
    """Solves whose damped-least-squares residual exceeded ``fallback_residual`` and that ran mink's QP."""
    qp_iterations: int = 0
    """mink QP iterations (``solve_ik`` calls) run by those fallbacks."""
    rescues: int = 0
    """Fallbacks whose short QP still missed by >= 3 cm and that got the full QP schedule before failing."""
    failures: int = 0
    """Solves that ended with a position residual >= ``IK_FAILURE_RESIDUAL`` (3 cm)."""
    seconds: float = 0.0
    """Wall time spent in ``solve`` [s]."""
    resets: int = 0
    """``solve_reset`` calls (episode resets and the grasp generators' reachability checks)."""
    reset_qp_iterations: int = 0
    """mink QP iterations run by ``solve_reset``."""

    @property
    def fallback_rate(self) -> float:
        """Fraction of per-step solves that needed the QP fallback (0 when there were none)."""
        return self.fallbacks / self.solves if self.solves else 0.0

    def as_dict(self) -> dict[str, float]:
        return {**asdict(self), "fallback_rate": self.fallback_rate}

    def reset(self) -> None:
        for name, value in asdict(IKStats()).items():
            setattr(self, name, value)


class ArmIK:
    """Differential IK with warm start. ``solve`` for per-step tracking, ``solve_reset`` for long moves."""

    def __init__(self, *, position_cost: float = 1.0, orientation_cost: float = 0.5, tol_pos: float = 5e-4,
                 tol_rot: float = 5e-3, step_iterations: int = 3, reset_iterations: int = 300) -> None:
        self.model = ik_model()
        self.configuration = mink.Configuration(self.model)
        self.task = mink.FrameTask(C.EEF_SITE, "site", position_cost=position_cost,
                                   orientation_cost=orientation_cost, lm_damping=1e-3)
        self.posture = mink.PostureTask(self.model, cost=np.array([1e-2, 1e-2] + [1e-4] * 7))
        self.limits = [mink.ConfigurationLimit(self.model)]
        self.tol_pos, self.tol_rot = tol_pos, tol_rot
        self.step_iterations, self.reset_iterations = step_iterations, reset_iterations
        self._site = self.model.site(C.EEF_SITE).id
        self._rot_weight = float(np.sqrt(orientation_cost / position_cost))
        self._dls_eye = 1e-6 * np.eye(6)
        self.fallback_residual = 0.002
        """DLS position residual [m] above which a step falls back to mink's QP iterations."""
        self.fallback_stall = 1
        """The fallback QP stops at the first iteration that gains < 0.1 mm (the full schedule waits 20)."""
        self.fallback_dls_step = 0.05
        """On a step that falls back, a DLS that moved a joint by more than this [rad] is redone with each
        iteration's joint step capped at it, so the QP does not start from a configuration thrown far away."""
        self._jac = np.zeros((6, self.model.nv))
        self._q_lo, self._q_hi = self.model.jnt_range[:, 0].copy(), self.model.jnt_range[:, 1].copy()
        self.stats = IKStats()
        """Counters since construction or the last ``reset_stats``."""
        self._qp = QPStep(self.model, self.task, self.posture, self.limits[0], damping=1e-4)
        self.fast_qp = self._qp.available
        """QP iterations through ``QPStep`` (bit-identical to ``mink.solve_ik``, ~3x cheaper); False: mink's."""

    def reset_stats(self) -> IKStats:
        """Zero ``stats``; returns a copy of the counts before (e.g. for a periodic log line)."""
        before = replace(self.stats)
        self.stats.reset()
        return before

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

    def _iterate(self, pos: np.ndarray, rot: np.ndarray, iterations: int, tasks: list, stall: int = 20,
                 keep_best: bool = False) -> IKResult:
        """mink QP iterations towards the target; stop when converged or after ``stall`` iterations that gained
        < 0.1 mm. ``keep_best``: end at the iterate with the smallest position residual instead of the last one."""
        target = mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(rot), np.asarray(pos, dtype=np.float64))
        self.task.set_target(target)
        cfg = self.configuration
        site = cfg.data.site_xpos[self._site]
        it = 0
        best, best_it = np.inf, 0
        best_q, best_err = None, float(np.linalg.norm(site - pos))
        fast = self.fast_qp and len(tasks) == 2 and tasks[0] is self.task and tasks[1] is self.posture
        qp = self._qp
        frame_err = qp.frame_error(cfg) if fast else (None, None)
        for it in range(1, iterations + 1):  # noqa: B007 - reported
            if fast:
                vel = qp.velocity(cfg, *frame_err)
            else:
                vel = mink.solve_ik(cfg, tasks, 1.0, solver="daqp", damping=1e-4, limits=self.limits)
            cfg.integrate_inplace(vel, 1.0)
            if keep_best:
                e = float(np.linalg.norm(site - pos))
                if e < best_err:
                    best_q, best_err = cfg.q, e
            if fast:  # the same numbers as below (norm = sqrt(x.dot(x))), for less call overhead
                frame_err = qp.frame_error(cfg)
                err_pos, err_rot = frame_err[1][:3], frame_err[1][3:]
                pos_norm, rot_norm = math.sqrt(err_pos.dot(err_pos)), math.sqrt(err_rot.dot(err_rot))
            else:
                err = self.task.compute_error(cfg)
                pos_norm, rot_norm = np.linalg.norm(err[:3]), np.linalg.norm(err[3:])
            if pos_norm < self.tol_pos and rot_norm < self.tol_rot:
                break
            # Stalled (at joint limits or an unreachable target): stop once `stall` iterations gained < 0.1 mm.
            if pos_norm < best - 1e-4:
                best, best_it = pos_norm, it
            elif it - best_it >= stall:
                break
        if best_q is not None and best_err < np.linalg.norm(site - pos):
            cfg.update(best_q)
        site_pos = cfg.data.site_xpos[self._site]
        site_rot = cfg.data.site_xmat[self._site].reshape(3, 3)
        pos_err = float(np.linalg.norm(site_pos - pos))
        cos = np.clip((np.trace(rot @ site_rot.T) - 1.0) / 2.0, -1.0, 1.0)
        return IKResult(cfg.q.copy(), pos_err, float(np.arccos(cos)), pos_err < C.IK_FAILURE_RESIDUAL, it)

    def solve(self, pos: np.ndarray, rot: np.ndarray) -> IKResult:
        """Track a target pose from the previous solution; see ``_solve``. Counted in ``stats``."""
        t = time.perf_counter()
        res = self._solve(pos, rot)
        st = self.stats
        st.seconds += time.perf_counter() - t
        st.solves += 1
        st.failures += not res.success
        return res

    def _solve(self, pos: np.ndarray, rot: np.ndarray) -> IKResult:
        """Track a target pose from the previous solution (the target moves <= 2 mm / 0.01 rad per step).

        Per-step tracking uses a few damped-least-squares iterations with joint-limit clamping on the same model
        instead of mink's QP: for steps this small the limits act as box clamps, and the QP set-up would cost more
        than the 5 physics steps it serves (see ``benchmarks/env_step.py``). Large moves use ``solve_reset``.

        When the DLS leaves more than ``fallback_residual`` (a target beyond reach, or the limits), mink's QP
        continues from its result (redone with joint steps capped at ``fallback_dls_step`` if it threw a joint).
        The QP trades orientation for position differently (its SE3 error), which is what keeps a pushing policy
        from failing early; its gain comes almost entirely from the first iterations, so it stops at the first one
        that gains < 0.1 mm and keeps its best iterate (an unreachable target lasts for many steps, and running the
        20-iteration stall window on each cost ~5x more QP iterations). Only a step that would fail (>= 3 cm) gets
        the full schedule, as before. The better of DLS and QP is returned.
        A step the DLS reaches within ``fallback_residual`` is computed exactly as before.
        """
        cfg = self.configuration
        q_prev = cfg.q
        q, err, it = self._dls(pos, rot, q_prev.copy(), np.inf)
        if err[:3] @ err[:3] > self.fallback_residual**2 and np.abs(q - q_prev).max() > self.fallback_dls_step:
            # Near a singularity the lightly damped DLS can throw joints by radians without getting there; on a
            # step that falls back anyway the QP starts from a bounded DLS instead.
            cfg.update(q_prev)
            q, err, it2 = self._dls(pos, rot, q_prev.copy(), self.fallback_dls_step)
            it += it2
        pos_err = float(np.sqrt(err[:3] @ err[:3]))
        dls = IKResult(q.copy(), pos_err, float(np.sqrt(err[3:] @ err[3:])), pos_err < C.IK_FAILURE_RESIDUAL, it)
        if pos_err <= self.fallback_residual:
            return dls
        st = self.stats
        st.fallbacks += 1
        self.posture.set_target(q)
        tasks = [self.task, self.posture]
        full = self.reset_iterations // 10
        res = self._iterate(pos, rot, full, tasks, stall=self.fallback_stall, keep_best=True)
        n_qp = res.iterations
        if min(res.position_error, pos_err) >= C.IK_FAILURE_RESIDUAL:
            st.rescues += 1
            if pos_err < res.position_error:
                self.configuration.update(dls.qpos)
            res = self._iterate(pos, rot, full, tasks, keep_best=True)
            n_qp += res.iterations
        st.qp_iterations += n_qp
        if pos_err < res.position_error:
            self.configuration.update(dls.qpos)  # leave the warm start at the returned solution
            res = dls
        else:
            res.iterations = n_qp
        res.fallback = True
        return res

    def _dls(self, pos: np.ndarray, rot: np.ndarray, q: np.ndarray,
             max_step: float) -> tuple[np.ndarray, np.ndarray, int]:
        """Up to ``step_iterations`` DLS iterations from ``q`` (the configuration's current state), each joint step
        scaled to at most ``max_step`` [rad]; returns (q, pose error, iterations) and leaves the configuration at q."""
        model, data = self.model, self.configuration.data
        w = self._rot_weight
        tol_pos2, tol_rot2 = self.tol_pos**2, self.tol_rot**2
        err = self._pose_error(pos, rot, data)
        it = 0
        while it < self.step_iterations and (err[:3] @ err[:3] >= tol_pos2 or err[3:] @ err[3:] >= tol_rot2):
            it += 1
            mujoco.mj_jacSite(model, data, self._jac[:3], self._jac[3:], self._site)
            J = self._jac
            J[3:] *= w
            err[3:] *= w
            dq = J.T @ self._dls_solve(J, err)
            # Joints that would cross a limit are frozen and the step re-solved with the others (one active-set
            # pass), so the remaining joints take over the motion instead of the error piling up.
            blocked = ((q + dq < self._q_lo) & (dq < 0)) | ((q + dq > self._q_hi) & (dq > 0))
            if blocked.any():
                J[:, blocked] = 0.0
                dq = J.T @ self._dls_solve(J, err)
            big = np.abs(dq).max()
            if big > max_step:
                dq *= max_step / big
            q += dq
            np.clip(q, self._q_lo, self._q_hi, out=q)
            data.qpos[:] = q
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            err = self._pose_error(pos, rot, data)
        return q, err, it

    def _dls_solve(self, J: np.ndarray, err: np.ndarray) -> np.ndarray:
        """(J J^T + lambda I)^-1 err by MuJoCo's Cholesky routines (a 6x6 system; numpy's solve costs ~10x more)."""
        A = J @ J.T + self._dls_eye
        mujoco.mju_cholFactor(A, 0.0)
        out = np.empty(6)
        mujoco.mju_cholSolve(out, A, err)
        return out

    def _pose_error(self, pos: np.ndarray, rot: np.ndarray, data: mujoco.MjData) -> np.ndarray:
        """[target - position, rotation vector of R_target R^T] in the world frame."""
        err = np.empty(6)
        err[:3] = pos - data.site_xpos[self._site]
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, (rot @ data.site_xmat[self._site].reshape(3, 3).T).ravel())
        mujoco.mju_quat2Vel(err[3:], quat, 1.0)
        return err

    def solve_reset(self, pos: np.ndarray, rot: np.ndarray) -> IKResult:
        """Reach a distant target, regularising the torso towards upright (the reference's "reset mode").

        Differential IK from the initial arm posture can stall in a local minimum at the joint limits, so a second
        start from a reaching posture over the table is tried when the first misses by more than 5 mm; the better
        of the two is kept.
        """
        self.stats.resets += 1
        self.posture.set_target(np.zeros(self.model.nq))
        best = self._iterate(pos, rot, self.reset_iterations, [self.task, self.posture])
        self.stats.reset_qp_iterations += best.iterations
        if best.position_error > 0.005:
            self.set_qpos(READY_POSTURE)
            other = self._iterate(pos, rot, self.reset_iterations, [self.task, self.posture])
            self.stats.reset_qp_iterations += other.iterations
            if other.position_error < best.position_error:
                return other
            self.set_qpos(best.qpos)  # leave the warm start at the better solution
        return best
