"""How an ``ICubGraspEnv`` episode starts, and ``EpisodeStart``: the state that leaves, small enough to pickle.

A start attempt (spec 2.7) settles the object at a random pose, asks the grasp generator for a grasp (perception),
solves the IK to the 10 cm pre-grasp, moves there in 50 minimum-jerk steps with the fingers open, and approaches the
5 cm pre-grasp in 50 x 1 mm env steps (not counted). The env retries at a new object pose when one fails
(``attempt_start``), and after ``max_reset_attempts`` starts an episode that ends at once (``give_up_start``).

A reset costs ~0.5 s while an episode's steps cost ~1 ms each, so resets are about half of a training run's env time.
Because a reset's result depends only on its seed (or on ``np_random``'s state), another process can compute it
ahead and hand it over (``envs.fast_resets``). Pickling the whole ``MjData`` would send ~20 MB (its arena); this
sends MuJoCo's integration state (``mjSTATE_INTEGRATION``: everything a step reads) and rebuilds the derived
quantities with ``mj_forward``, which is exactly how a reset ends.
"""

from __future__ import annotations

import copy
import dataclasses
import logging
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from envs import constants as C
from envs.grasping import GraspProposal, GraspScene, NoGraspFound
from envs.ik import IKResult, IKStats
from envs.reward import NO_GRASP_CAUSE
from envs.rotations import matrix_to_quat, matrix_to_ypr, yaw_matrix

if TYPE_CHECKING:
    from envs.icub_grasp_env import ICubGraspEnv

log = logging.getLogger(__name__)

_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION
_SETTLE_SUBSTEPS = 20
"""Physics steps the object settles on the table before the generator sees it."""
_MINJERK_STEPS, _MINJERK_HORIZON = 50, 40
"""Env steps of the move to the 10 cm pre-grasp, and the step at which the minimum-jerk profile arrives."""
_PREAPPROACH_STEPS = 50
"""1 mm env steps from the 10 cm to the 5 cm pre-grasp."""

EPISODE_ATTRS = ("proposal", "steps", "_no_grasp", "_object_center", "_object_center_f32", "_object_init_pose",
                 "_target_pos", "_target_ypr", "_n_contacts", "_touched_2", "_dist", "_lift_target_z",
                 "_prev_object_z", "_ik_fallback", "_unstable")
"""The env's per-episode attributes a reset sets (the test compares whole episodes, so a missing one shows)."""


@dataclass
class EpisodeStart:
    physics: np.ndarray
    """MuJoCo's integration state (qpos, qvel, act, ctrl, warm start, time, applied forces ...)."""
    rng: np.random.Generator
    """``np_random`` after the reset (the next seedless reset continues from it)."""
    rng_seed: int | None
    attrs: dict[str, Any]
    ik_qpos: np.ndarray
    """The IK's warm start (each solve starts from the previous solution)."""
    ik_stats: dict[str, float] = dataclasses.field(default_factory=dict)
    """What the reset added to ``ArmIK.stats`` (set by whoever ran it, so the counters stay complete)."""

    @classmethod
    def capture(cls, env: ICubGraspEnv) -> EpisodeStart:
        m, d = env.model, env.data
        physics = np.empty(mujoco.mj_stateSize(m, _SPEC))
        mujoco.mj_getState(m, d, physics, _SPEC)
        attrs = {name: copy.deepcopy(getattr(env, name, None)) for name in EPISODE_ATTRS}
        return cls(physics, copy.deepcopy(env.np_random), env.np_random_seed, attrs, env.ik.qpos)

    def restore(self, env: ICubGraspEnv) -> None:
        m, d = env.model, env.data
        mujoco.mj_resetData(m, d)  # also zeroes the warning counters, as a reset does
        mujoco.mj_setState(m, d, self.physics, _SPEC)
        mujoco.mj_forward(m, d)
        env._np_random, env._np_random_seed = copy.deepcopy(self.rng), self.rng_seed
        for name, value in self.attrs.items():
            setattr(env, name, copy.deepcopy(value))
        env.ik.set_qpos(self.ik_qpos)
        stats = env.ik.stats
        for name, value in self.ik_stats.items():
            setattr(stats, name, getattr(stats, name) + value)


def stats_delta(before: IKStats, after: IKStats) -> dict[str, float]:
    """``after - before`` per counter of ``IKStats``."""
    return {f.name: getattr(after, f.name) - getattr(before, f.name) for f in dataclasses.fields(IKStats)}


def attempt_start(env: ICubGraspEnv) -> bool:
    """One start attempt at a new object pose; False when the generator finds no reachable grasp or the approach
    fails (IK failure, unstable simulation, object knocked over), and the env should resample the pose."""
    scene = _settle_new_pose(env)
    try:
        proposal = env.generator.propose(scene)
    except NoGraspFound as exc:
        log.debug("%s", exc)
        return False
    p10 = proposal.pregrasp_position(0.10)
    if env.reuse_check_ik:  # superquadric and vgn checked this very solve (same start and target)
        res = scene.reset_ik(p10, proposal.rotation)
    else:
        env.ik.set_qpos(env._arm_q0)
        res = env.ik.solve_reset(p10, proposal.rotation)
    if not res.success:
        return False
    env.proposal = proposal
    env._object_center = proposal.object_center.copy()
    env._object_center_f32 = env._object_center.astype(np.float32)
    _move_min_jerk(env, res)
    env._target_pos = p10.copy()
    env._target_ypr = matrix_to_ypr(proposal.rotation)
    env._n_contacts, env._touched_2 = 0, False
    env._dist = env._hand_axis_distance()
    env._lift_target_z = env._object_init_pose[2] + C.LIFT_HEIGHT
    if not _pre_approach(env, proposal.pregrasp_position() - p10):
        return False
    # The derived quantities (sites, contacts, sensors) of the state the episode starts from, not of the last
    # substep's start: the first observation then describes that state, and a restored state (mj_setState +
    # mj_forward, ``EpisodeStart``) reproduces it exactly. mj_forward leaves the integration state as it is.
    mujoco.mj_forward(env.model, env.data)
    return True


def _settle_new_pose(env: ICubGraspEnv) -> GraspScene:
    """Initial robot posture, object at a random pose settled on the table; the scene the generator sees."""
    m, d = env.model, env.data
    mujoco.mj_resetData(m, d)
    d.qpos[:] = env._init_qpos
    d.ctrl[:] = env._init_ctrl
    _place_object(env)
    mujoco.mj_forward(m, d)
    mujoco.mj_step(m, d, nstep=_SETTLE_SUBSTEPS)
    env._object_init_pose = np.concatenate([env.object_pos, env.object_quat])
    # The generator gets its own stream drawn from the episode's seed, so a proposal depends only on the seed
    # (not on how many episodes this env instance ran before: workers and resumes give the same episodes).
    gen_rng = np.random.default_rng(int(env.np_random.integers(0, 2**63 - 1)))
    return GraspScene(m, d, env.object, env.ik, env._arm_q0.copy(), gen_rng, render_depth=env._render_depth)


def _place_object(env: ICubGraspEnv) -> None:
    """Object at a uniform position in the placement area, with a uniform yaw, just above the table."""
    rng, qadr = env.np_random, env._obj_qadr
    x = rng.uniform(*C.OBJECT_X_RANGE)
    y = rng.uniform(*C.OBJECT_Y_RANGE)
    yaw = rng.uniform(0.0, 2 * np.pi)
    env.data.qpos[qadr:qadr + 3] = (x, y, C.TABLE_TOP_Z + env.object.rest_height + 1e-3)
    env.data.qpos[qadr + 3:qadr + 7] = matrix_to_quat(yaw_matrix(yaw))


def _move_min_jerk(env: ICubGraspEnv, res: IKResult) -> None:
    """Minimum-jerk joint-space move of the arm to the IK solution (fingers held open)."""
    m, d, act = env.model, env.data, env._ik_act
    q0, qf = d.ctrl[act].copy(), res.qpos
    for i in range(1, _MINJERK_STEPS + 1):
        tau = min(i / _MINJERK_HORIZON, 1.0)
        d.ctrl[act] = q0 + (qf - q0) * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)
        mujoco.mj_step(m, d, nstep=C.N_SUBSTEPS)


def _pre_approach(env: ICubGraspEnv, offset: np.ndarray) -> bool:
    """``offset`` [m] in ``_PREAPPROACH_STEPS`` equal Cartesian deltas through the normal step; False if the IK
    fails, the simulation diverges or the object is knocked below ``MOVED_OBJECT_HEIGHT``."""
    delta = np.zeros(C.ACTION_DIM)
    delta[:3] = offset / _PREAPPROACH_STEPS
    for _ in range(_PREAPPROACH_STEPS):
        ik_failed = env._apply(delta)
        env._update_contacts()
        if ik_failed or env._unstable or env.object_pos[2] < C.MOVED_OBJECT_HEIGHT:
            return False
    return True


def give_up_start(env: ICubGraspEnv, seed: int | None) -> None:
    """No reachable grasp on any of ``max_reset_attempts`` object poses: rather than raise out of ``reset`` (which
    would stop a vector env, a collection or a training run), start an episode that ends at its first step with
    cause ``no_reachable_grasp`` (truncated, reward 0, nothing simulated). The robot waits in its initial posture
    beside the last object pose; the proposal is a placeholder at the object (score -inf)."""
    log.warning("no reachable grasp for %s after %d object poses (generator %s, seed %s): the episode ends at its "
                "first step with cause %s", env.object.name, env.config.max_reset_attempts,
                env.generator.name, seed, NO_GRASP_CAUSE)
    m, d = env.model, env.data
    pose = env._object_init_pose.copy()
    mujoco.mj_resetData(m, d)
    d.qpos[:] = env._init_qpos
    d.ctrl[:] = env._init_ctrl
    d.qpos[env._obj_qadr:env._obj_qadr + 7] = pose
    mujoco.mj_forward(m, d)
    env._no_grasp = True
    centre = pose[:3].copy()
    env.proposal = GraspProposal(position=centre, rotation=np.eye(3), object_center=centre,
                                 score=-math.inf, generator=env.generator.name)
    env._object_center = centre
    env._object_center_f32 = centre.astype(np.float32)
    pos, rot = env.eef_pose()
    env._target_pos, env._target_ypr = pos, matrix_to_ypr(rot)
    env._n_contacts, env._touched_2 = 0, False
    env._dist = env._hand_axis_distance()
    env._lift_target_z = pose[2] + C.LIFT_HEIGHT
