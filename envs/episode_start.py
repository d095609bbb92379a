"""``EpisodeStart``: the state a reset leaves in an ``ICubGraspEnv``, small enough to send between processes.

A reset (object pose, grasp generator, approach) costs ~0.5 s while an episode's steps cost ~1 ms each, so resets
are about half of a training run's env time. Because a reset's result depends only on its seed (or on ``np_random``'s
state), another process can compute it ahead and hand it over (``envs.fast_resets``). Pickling the whole ``MjData``
would send ~20 MB (its arena); this sends MuJoCo's integration state (``mjSTATE_INTEGRATION``: everything a step
reads) and rebuilds the derived quantities with ``mj_forward``, which is exactly how a reset ends.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from envs.ik import IKStats

if TYPE_CHECKING:
    from envs.icub_grasp_env import ICubGraspEnv

_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION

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
