"""``QPStep``: one iteration of mink's IK QP for the arm, transcribed so that it costs a third of ``mink.solve_ik``.

Kept out of the solver (``envs.ik``) because it is a line-by-line mirror of mink's internals: it must change
whenever mink's ``solve_ik`` does, and ``tests/envs/test_ik.py`` pins it to mink bit for bit.
"""

from __future__ import annotations

from ctypes import c_int

import daqp
import mink
import mujoco
import numpy as np


class QPStep:
    """mink's ``solve_ik(cfg, [frame_task, posture_task], 1.0, solver="daqp", damping, limits=[joint limits])`` for
    this IK's one problem shape, with the same arithmetic in the same order and the same daqp call, so its
    velocity is bit-for-bit mink's (``tests/envs/test_ik.py`` checks that on many configurations and targets).

    mink builds that QP through generic layers (task and limit objects, ``qpsolvers.Problem``, the solver
    dispatch, a limit check that only logs): about 2/3 of an iteration's time on this 9-joint arm. Here the
    constant parts (the limits' projection, ``daqp``'s sense and lower-bound vectors) are made once and the
    stacked arrays are filled in place. ``available`` is False where the problem is not the shape this covers
    (then ``ArmIK`` uses mink).
    """

    def __init__(self, model: mujoco.MjModel, task: mink.FrameTask, posture: mink.PostureTask,
                 limit: mink.ConfigurationLimit, damping: float) -> None:
        from mink.lie import _lie_ops_c as native  # mink's native SE(3) ops (mink uses them when importable)

        self.model, self.task, self.posture, self.damping = model, task, posture, damping
        self._native = native
        nv = model.nv
        self.available = (
            model.nq == nv and model.neq == 0 and task.frame_type == "site"
            and bool(np.all(model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE)) and bool(np.all(model.jnt_limited))
            and posture._v_ids is None and len(limit._ball_qposadr) == 0 and limit.projection_matrix is not None
            and getattr(mink.configuration, "_native", None) is not None
            and getattr(mink.tasks.frame_task, "_native", None) is not None)
        self._site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, task.frame_name)
        self._limit = limit
        self._G = np.vstack([limit.projection_matrix, -limit.projection_matrix])
        m = len(limit.indices)
        self._blower = np.full(2 * m, -1e30)
        self._sense = np.zeros(2 * m, dtype=c_int)
        self._eye = np.eye(nv)
        # Work arrays: W stacks the weighted Jacobians (task rows, then posture rows) as mink's np.vstack does, e
        # the weighted errors as its np.concatenate, h the limits as its np.hstack (same values, same layout).
        self._W = np.empty((6 + nv, nv))
        self._e = np.empty(6 + nv)
        self._h = np.empty(2 * m)
        self._jac = np.empty((6, nv))
        self._qvel = np.empty(nv)
        self._dq_max, self._dq_min = np.empty(nv), np.empty(nv)
        self._m = m

    def frame_error(self, cfg: mink.Configuration) -> tuple[np.ndarray, np.ndarray]:
        """The site pose (wxyz_xyz) and ``FrameTask.compute_error`` at the configuration (the same values)."""
        data = cfg.data
        frame = self._native.xmat_xpos_to_wxyz_xyz(data.site_xmat[self._site], data.site_xpos[self._site])
        return frame, self._native.se3_rminus(self.task.transform_target_to_world.wxyz_xyz, frame)

    def velocity(self, cfg: mink.Configuration, frame: np.ndarray | None = None,
                 error: np.ndarray | None = None) -> np.ndarray:
        """The QP step at the configuration; ``frame, error``: its ``frame_error`` if already computed."""
        native, model, data = self._native, self.model, cfg.data
        task, posture, limit = self.task, self.posture, self._limit
        nv, W, e = model.nv, self._W, self._e
        q = data.qpos
        # FrameTask._error_and_jacobian + Task._weighted_residual
        xmat = data.site_xmat[self._site]
        if frame is None or error is None:
            frame, error = self.frame_error(cfg)
        jac = self._jac
        mujoco.mj_jacSite(model, data, jac[:3], jac[3:], self._site)
        jac = native.se3_rotation_adjoint_from_xmat(xmat) @ jac
        target = task.transform_target_to_world.wxyz_xyz
        jacobian = -native.se3_jlog(native.se3_inverse_multiply(target, frame)) @ jac
        np.multiply(task.cost, -task.gain * error, out=e[:6])
        np.multiply(task.cost[:, None], jacobian, out=W[:6])
        mu_task = task.lm_damping * float(e[:6] @ e[:6])
        # PostureTask.compute_error / compute_jacobian + Task._weighted_residual
        qvel = self._qvel
        mujoco.mj_differentiatePos(model, qvel, 1.0, posture.target_q, q)
        np.multiply(posture.cost, -posture.gain * qvel, out=e[6:])
        np.multiply(posture.cost[:, None], self._eye, out=W[6:])
        mu_posture = posture.lm_damping * float(e[6:] @ e[6:])
        # solve_ik._compute_qp_objective
        mu_total = 0.0
        mu_total += mu_task
        mu_total += mu_posture
        H = W.T @ W
        c = -(e @ W)
        H.flat[:: nv + 1] += self.damping + mu_total
        # ConfigurationLimit.compute_qp_inequalities
        dq_max, dq_min, h, m = self._dq_max, self._dq_min, self._h, self._m
        mujoco.mj_differentiatePos(model, dq_max, 1.0, q, limit.upper)
        mujoco.mj_differentiatePos(model, dq_min, 1.0, limit.lower, q)
        np.multiply(limit.gain, dq_max[limit.indices], out=h[:m])
        np.multiply(limit.gain, dq_min[limit.indices], out=h[m:])
        # qpsolvers' daqp_solve_problem (inequalities only)
        x, _, exitflag, _ = daqp.solve(H, c, self._G.copy(), h.copy(), self._blower.copy(), self._sense.copy(),
                                       primal_start=None)
        if exitflag <= 0:
            raise mink.NoSolutionFound("daqp")
        return x / 1.0

