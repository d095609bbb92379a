"""The generic loop: every method runs end to end on Pendulum, and SAC learns it (slow)."""

from __future__ import annotations

import os

import gymnasium as gym
import numpy as np
import pytest
import torch

from gpayn_policies.buffer import Batch
from gpayn_policies.config import SACConfig
from gpayn_policies.errors import PolicyConfigError
from gpayn_policies.loop import train_sac

from .conftest import make_batch

PENDULUM_OBS, PENDULUM_ACTION = 3, 1


def _tiny(method: str, **overrides) -> SACConfig:
    defaults = {"hidden_sizes": (16, 16), "batch_size": 32, "buffer_size": 500, "train_freq": 5,
                "target_entropy": None, "awac_offline_steps": 7}
    return SACConfig(method=method, **(defaults | overrides))


def _demos(n: int = 64) -> Batch:
    return make_batch(n, seed=3, obs_dim=PENDULUM_OBS, action_dim=PENDULUM_ACTION)


@pytest.mark.parametrize("method", ["sac", "gpayn", "oerld", "awac"])
def test_every_method_trains_end_to_end(method: str) -> None:
    demos = None if method == "sac" else _demos()
    seen: list[int] = []
    result = train_sac("Pendulum-v1", _tiny(method), steps=100, seed=0, demos=demos, eval_episodes=1,
                       on_update=lambda i, m: seen.append(i))
    # every 5th step once the agent buffer holds a batch (32 rows); G-PAYN/AWAC buffers start with 64 demos
    online_updates = {"sac": 14, "oerld": 14, "gpayn": 20, "awac": 100}[method]
    assert result.updates == online_updates and seen[-1] == result.updates + result.offline_updates
    assert result.offline_updates == (7 if method == "awac" else 0)
    assert len(result.eval_returns) == 1 and np.isfinite(result.final_eval_return)
    assert all(np.isfinite(v) for v in result.last_metrics.values())


def test_gpayn_demos_are_in_the_agent_buffer_and_oerld_keeps_them_apart() -> None:
    sizes: dict[str, int] = {}
    for method in ("gpayn", "oerld"):
        result = train_sac("Pendulum-v1", _tiny(method), steps=10, seed=0, demos=_demos(), eval_episodes=0)
        sizes[method] = result.updates
    assert sizes["gpayn"] == 2  # 64 demos >= batch 32: updates start at step 5
    assert sizes["oerld"] == 0  # the agent buffer holds only the 10 online rows


def test_demos_are_refused_for_sac_and_required_for_the_others() -> None:
    with pytest.raises(PolicyConfigError, match="'sac' uses no demonstrations"):
        train_sac("Pendulum-v1", _tiny("sac"), steps=1, demos=_demos())
    with pytest.raises(PolicyConfigError, match="'oerld' needs demonstrations"):
        train_sac("Pendulum-v1", _tiny("oerld"), steps=1)


def test_non_box_spaces_are_refused_with_a_hint() -> None:
    with pytest.raises(PolicyConfigError, match="Box observation and action spaces"):
        train_sac("CartPole-v1", _tiny("sac"), steps=1)


def _random_policy_return(episodes: int, seed: int) -> float:
    env = gym.make("Pendulum-v1")
    env.action_space.seed(seed)
    returns = []
    for i in range(episodes):
        env.reset(seed=seed + 10_000 + i)
        total, done = 0.0, False
        while not done:
            _, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    return float(np.mean(returns))


@pytest.mark.slow
def test_sac_learns_pendulum() -> None:
    """2 x 256 nets, one update per step, lr 1e-3 (the RL-zoo Pendulum setting); full: 6000 steps to > -300.

    GPAYN_REDUCED=1: 3000 steps, and the deterministic policy must beat a uniform-random one by 400.
    """
    reduced = os.environ.get("GPAYN_REDUCED") == "1"
    steps = 3000 if reduced else 6000
    cfg = SACConfig(hidden_sizes=(256, 256), train_freq=1, learning_starts=500, target_entropy=None,
                    actor_lr=1e-3, critic_lr=1e-3, alpha_lr=1e-3, total_steps=steps)
    torch.manual_seed(0)
    result = train_sac("Pendulum-v1", cfg, seed=0, eval_episodes=5)
    assert result.updates == steps - 500
    if reduced:
        random_return = _random_policy_return(5, seed=0)
        assert result.final_eval_return > random_return + 400, (result.final_eval_return, random_return)
    else:
        assert result.final_eval_return > -300, result.eval_returns


def test_gpayn_keep_demos_keeps_every_demo_through_training() -> None:
    cfg = _tiny("gpayn", buffer_size=80, demo_replacement="keep_demos")
    result = train_sac("Pendulum-v1", cfg, steps=200, seed=0, demos=_demos(64), eval_episodes=0)
    fifo = train_sac("Pendulum-v1", _tiny("gpayn", buffer_size=80), steps=200, seed=0, demos=_demos(64),
                     eval_episodes=0)
    assert result.updates == fifo.updates == 40
    assert result.buffer.num_demos() == 64  # online data recycled the 16 online rows only
    assert fifo.buffer.num_demos() == 0  # reference behaviour: 200 online rows overwrote all 64 demos
