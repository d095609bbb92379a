"""Prefetched and remembered resets (``envs.fast_resets``) give the very episodes a plain env gives."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from envs import ICubGraspEnv
from envs.fast_resets import FastResets
from envs.make import make_env

KW = {"object": "004_sugar_box", "grasp_generator": "superquadric", "max_episode_steps": 60}


def _same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def _episode(env, rng: np.random.Generator, steps: int) -> list:
    """``steps`` random actions (or until the episode ends): observations, rewards and flags."""
    out = []
    for _ in range(steps):
        obs, reward, term, trunc, info = env.step(rng.uniform(-1, 1, 15).astype(np.float32))
        out.append((obs, reward, term, trunc, info["cause"]))
        if term or trunc:
            break
    return out


def _same_episode(a: list, b: list) -> bool:
    return len(a) == len(b) and all(_same(x[0], y[0]) and x[1:] == y[1:] for x, y in zip(a, b, strict=True))


def test_episode_start_round_trips_through_a_pickle():
    a, b = ICubGraspEnv(**KW), ICubGraspEnv(**KW)
    obs_a, info_a = a.reset(seed=11)
    b.restore_episode_start(pickle.loads(pickle.dumps(a.episode_start())))
    obs_b, info_b = b.first_observation()
    assert _same(obs_a, obs_b) and _same(info_a, info_b)
    assert _same_episode(_episode(a, np.random.default_rng(0), 40), _episode(b, np.random.default_rng(0), 40))
    # the next seedless reset continues from the restored np_random
    assert _same(a.reset()[0], b.reset()[0])


def test_prefetched_resets_equal_computed_ones():
    plain = ICubGraspEnv(**KW)
    fast = make_env("gpayn/ICubGrasp-v0", prefetch_resets=True, **KW)
    assert isinstance(fast, FastResets)
    try:
        # the helper starts at the first seedless reset; a seeded one discards its answer and is computed here
        seeds = [3, None, None, None, 8, None]
        for i, seed in enumerate(seeds):
            obs_p, info_p = plain.reset(seed=seed)
            obs_f, info_f = fast.reset(seed=seed)
            assert _same(obs_p, obs_f), f"reset {i}"
            assert info_p["grasp_position"].tolist() == info_f["grasp_position"].tolist()
            rng_p, rng_f = np.random.default_rng(i), np.random.default_rng(i)
            assert _same_episode(_episode(plain, rng_p, 30), _episode(fast, rng_f, 30)), f"episode {i}"
        assert fast.stats == {"computed": 3, "prefetched": 3}
        # the IK counters include the resets the helper ran
        assert fast.unwrapped.ik.stats.resets == plain.ik.stats.resets
    finally:
        fast.close()


def test_remembered_resets_replay_their_seed():
    plain = ICubGraspEnv(**KW)
    fast = make_env("gpayn/ICubGrasp-v0", memo_resets=True, **KW)
    for round_ in range(2):
        for seed in (21, 22):
            obs_p, _ = plain.reset(seed=seed)
            obs_f, _ = fast.reset(seed=seed)
            assert _same(obs_p, obs_f)
            rng_p, rng_f = np.random.default_rng(seed + round_), np.random.default_rng(seed + round_)
            assert _same_episode(_episode(plain, rng_p, 20), _episode(fast, rng_f, 20))
    assert fast.stats == {"computed": 2, "remembered": 2}
    fast.close()


@pytest.mark.parametrize("flag", ["prefetch_resets", "memo_resets"])
def test_plain_env_without_the_flags(flag):
    assert isinstance(make_env("gpayn/ICubGrasp-v0", **{flag: False}), ICubGraspEnv)


def test_a_dead_helper_only_costs_speed(caplog):
    """The helper process killed between two resets: a warning, and the resets are computed here, unchanged."""
    plain = ICubGraspEnv(**KW)
    fast = make_env("gpayn/ICubGrasp-v0", prefetch_resets=True, **KW)
    try:
        assert _same(plain.reset(seed=5)[0], fast.reset(seed=5)[0])
        assert fast._proc is None  # not started before the first seedless reset
        assert _same(plain.reset()[0], fast.reset()[0])
        fast._proc.kill()
        fast._proc.join()
        for _ in range(2):
            assert _same(plain.reset()[0], fast.reset()[0])
        assert "reset helper process ended" in caplog.text and fast._proc is None
        assert fast.stats == {"computed": 4}
    finally:
        fast.close()
