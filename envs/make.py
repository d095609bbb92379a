"""Env factories that pickle cheaply into vector-env worker processes (they import ``envs`` and gymnasium only).

``make_env("gpayn/ICubGrasp-v0", **kwargs)`` builds the iCub grasping env (``prefetch_resets`` / ``memo_resets``:
wrapped in ``envs.fast_resets.FastResets``); any other Gymnasium id with Box
observation and action spaces is made with ``gymnasium.make`` and its actions rescaled from the policy box [-1, 1],
so one training loop serves both (the SAC core is checked on Pendulum-v1 that way).
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import gymnasium as gym
import numpy as np

SINGLE_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
"""BLAS/OpenMP thread variables a spawned env process reads at start-up (set to 1: one core per env process)."""


def make_env(env_id: str, **kwargs: object) -> gym.Env:
    from envs import ENV_ID, ICubGraspEnv

    if env_id == ENV_ID:
        prefetch, memo = bool(kwargs.pop("prefetch_resets", False)), bool(kwargs.pop("memo_resets", False))
        env = ICubGraspEnv(**kwargs)  # type: ignore[arg-type]
        if prefetch or memo:
            from envs.fast_resets import FastResets

            return FastResets(env, kwargs, prefetch=prefetch, memo=memo)
        return env
    env = gym.make(env_id, **kwargs)
    if not isinstance(env.observation_space, gym.spaces.Box) or not isinstance(env.action_space, gym.spaces.Box):
        raise ValueError(f"{env_id} needs Box observation and action spaces, got {type(env.observation_space).__name__}"
                         f" and {type(env.action_space).__name__}")
    if not (np.all(np.isfinite(env.action_space.low)) and np.all(np.isfinite(env.action_space.high))):
        raise ValueError(f"{env_id}: the action space must be bounded to map [-1, 1] actions onto it")
    return gym.wrappers.RescaleAction(env, -1.0, 1.0)


def env_factory(env_id: str, **kwargs: object) -> Callable[[], gym.Env]:
    """A picklable zero-argument constructor (for ``gymnasium.vector`` workers)."""
    return functools.partial(make_env, env_id, **kwargs)


def vector_env(env_id: str, num_envs: int, *, processes: bool, autoreset: bool = True,
               **kwargs: object) -> gym.vector.VectorEnv:
    """``num_envs`` copies: one worker process each (``processes``; started with ``spawn``) or all in this process.

    ``autoreset``: finished episodes restart in the same step (their last observation in ``info["final_obs"]``);
    without it the caller resets finished envs itself (``reset(options={"reset_mask": ...})``), e.g. to give every
    evaluation episode its own seed.
    """
    fns = [env_factory(env_id, **kwargs) for _ in range(num_envs)]
    mode = gym.vector.AutoresetMode.SAME_STEP if autoreset else gym.vector.AutoresetMode.DISABLED
    if processes:
        return gym.vector.AsyncVectorEnv(fns, autoreset_mode=mode, context="spawn")
    return gym.vector.SyncVectorEnv(fns, autoreset_mode=mode)
