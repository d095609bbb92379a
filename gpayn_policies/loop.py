"""A small online training loop for any Gymnasium env with Box observations and Box actions.

Read top to bottom: build agent and buffer; put the demonstrations where the method wants them; (AWAC) learn
offline on them; then act, store, update every ``train_freq`` steps, evaluate. The agent acts in [-1, 1]^A and the
loop maps actions to the env's bounds, so the buffer (and every demo) holds scaled actions, as in the reference.

The full G-PAYN training CLI (dataset loading, checkpoints, cards) builds on this loop later.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
import torch

from gpayn_policies.agent import SACAgent, UpdateMetrics
from gpayn_policies.buffer import Batch, ReplayBuffer
from gpayn_policies.config import SACConfig
from gpayn_policies.errors import PolicyConfigError

logger = logging.getLogger(__name__)


@dataclass
class TrainResult:
    """What a run did: counters, wall time, deterministic evaluations and the last update's metrics."""

    env_steps: int = 0
    updates: int = 0
    offline_updates: int = 0
    wall_time_s: float = 0.0
    eval_steps: list[int] = field(default_factory=list)
    eval_returns: list[float] = field(default_factory=list)
    """Mean undiscounted return of the deterministic policy at each evaluation."""
    episode_returns: list[float] = field(default_factory=list)
    """Returns of the (stochastic) training episodes, in order."""
    last_metrics: Mapping[str, float] = field(default_factory=dict)
    """Metrics of the last gradient step (converted to floats when read)."""
    agent: SACAgent | None = None
    """The trained agent."""
    buffer: ReplayBuffer | None = None
    """The agent's replay buffer at the end of training."""

    @property
    def final_eval_return(self) -> float:
        return self.eval_returns[-1] if self.eval_returns else float("nan")


def _box_dims(env: gym.Env) -> tuple[int, int]:
    obs_space, act_space = env.observation_space, env.action_space
    if not isinstance(obs_space, gym.spaces.Box) or not isinstance(act_space, gym.spaces.Box):
        raise PolicyConfigError(
            f"train_sac needs Box observation and action spaces, got {type(obs_space).__name__} and "
            f"{type(act_space).__name__}; flatten Dict observations first (gymnasium.wrappers.FlattenObservation)"
        )
    if not (np.all(np.isfinite(act_space.low)) and np.all(np.isfinite(act_space.high))):
        raise PolicyConfigError("the action space must be bounded to map [-1, 1] actions onto it")
    return int(np.prod(obs_space.shape)), int(np.prod(act_space.shape))


def _flat(obs: np.ndarray) -> np.ndarray:
    return np.asarray(obs, dtype=np.float32).reshape(-1)


def _to_env_action(env: gym.Env, action: np.ndarray) -> np.ndarray:
    """[-1, 1] -> [low, high] (SB3's ``unscale_action``)."""
    low, high = env.action_space.low, env.action_space.high
    return (low + 0.5 * (action + 1.0) * (high - low)).reshape(env.action_space.shape).astype(env.action_space.dtype)


def evaluate(agent: SACAgent, env: gym.Env, episodes: int, seed: int | None = None) -> list[float]:
    """Undiscounted returns of ``episodes`` deterministic (tanh(mu)) episodes."""
    returns = []
    for i in range(episodes):
        obs, _ = env.reset(seed=None if seed is None else seed + i)
        total, done = 0.0, False
        while not done:
            action = agent.act(torch.from_numpy(_flat(obs)), deterministic=True).cpu().numpy()
            obs, reward, terminated, truncated, _ = env.step(_to_env_action(env, action))
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    return returns


def _demo_rows(demos: ReplayBuffer | Batch) -> Batch:
    rows = demos.as_batch() if isinstance(demos, ReplayBuffer) else demos
    return dataclasses.replace(rows, is_demo=torch.ones_like(rows.is_demo))


@contextlib.contextmanager
def _open_envs(env: str | gym.Env, eval_env: gym.Env | None) -> Iterator[tuple[gym.Env, gym.Env]]:
    """(training env, evaluation env); the ones made here from an env id are closed on exit."""
    with contextlib.ExitStack() as owned:
        train_env = owned.enter_context(contextlib.closing(gym.make(env))) if isinstance(env, str) else env
        if eval_env is None:
            eval_env = owned.enter_context(contextlib.closing(gym.make(env))) if isinstance(env, str) else train_env
        yield train_env, eval_env


def train_sac(
    env: str | gym.Env,
    cfg: SACConfig,
    steps: int | None = None,
    seed: int = 0,
    *,
    demos: ReplayBuffer | Batch | None = None,
    eval_env: gym.Env | None = None,
    eval_every: int = 0,
    eval_episodes: int = 5,
    device: torch.device | str = "cpu",
    on_update: Callable[[int, UpdateMetrics], None] | None = None,
) -> TrainResult:
    """Train ``cfg.method`` online for ``steps`` env steps (default ``cfg.total_steps``); returns a ``TrainResult``.

    ``demos`` (scaled actions) seed the agent buffer for G-PAYN and AWAC and form OERLD's separate demo buffer;
    plain SAC takes none. ``eval_every`` env steps (0: only at the end) ``eval_episodes`` deterministic episodes run on
    ``eval_env``: by default a fresh ``gym.make(env)`` for an env id, or the training env itself (like the reference,
    which then restarts the interrupted training episode). ``on_update(update_index, metrics)`` is called after each
    gradient step.
    """
    steps = cfg.total_steps if steps is None else steps
    if cfg.uses_demos != (demos is not None):
        need = "needs demonstrations (demos=...)" if cfg.uses_demos else "uses no demonstrations; pass demos=None"
        raise PolicyConfigError(f"method {cfg.method!r} {need}")
    torch.set_flush_denormal(True)  # denormal weights make CPU matmuls ~20x slower
    start_time = time.perf_counter()
    with _open_envs(env, eval_env) as (train_env, eval_env):
        obs_dim, action_dim = _box_dims(train_env)
        agent = SACAgent(obs_dim, action_dim, cfg, device=device, seed=seed)
        keep_demos = cfg.method == "gpayn" and cfg.demo_replacement == "keep_demos"
        buffer = ReplayBuffer(cfg.buffer_size, obs_dim, action_dim, device=device, keep_demos=keep_demos)
        sample_rng = torch.Generator(buffer.device).manual_seed(seed)
        action_rng = np.random.default_rng(seed)
        result = TrainResult()

        demo_buffer = None
        if demos is not None:
            rows = _demo_rows(demos)
            # OERLD keeps its demos apart; G-PAYN and AWAC start the agent buffer with them
            separate = cfg.method == "oerld"
            demo_buffer = ReplayBuffer(len(rows), obs_dim, action_dim, device=device) if separate else buffer
            demo_buffer.extend(rows)

        def update() -> None:
            demo_batch = demo_buffer.sample(cfg.oerld_demo_batch, sample_rng) if cfg.method == "oerld" else None
            metrics = agent.update(buffer.sample(cfg.batch_size, sample_rng), demo_batch)
            if on_update is not None:
                on_update(agent.num_updates, metrics)
            result.last_metrics = metrics

        def run_eval(step: int) -> None:
            returns = evaluate(agent, eval_env, eval_episodes, seed=seed + 10_000 + len(result.eval_returns))
            result.eval_steps.append(step)
            result.eval_returns.append(float(np.mean(returns)))
            logger.info("step %d: eval return %.2f (updates %d)", step, result.eval_returns[-1], agent.num_updates)

        if cfg.method == "awac":
            for _ in range(cfg.awac_offline_steps):
                update()
            result.offline_updates = agent.num_updates

        every, n_updates = cfg.update_schedule
        obs, _ = train_env.reset(seed=seed)
        obs = _flat(obs)
        episode_return = 0.0
        for step in range(1, steps + 1):
            if step <= cfg.learning_starts:
                action = action_rng.uniform(-1.0, 1.0, action_dim).astype(np.float32)
            else:
                action = agent.act(torch.from_numpy(obs)).cpu().numpy()
            next_obs, reward, terminated, truncated, _ = train_env.step(_to_env_action(train_env, action))
            next_obs = _flat(next_obs)
            buffer.add(obs, action, float(reward), next_obs, terminated, truncated)
            episode_return += float(reward)
            obs = next_obs
            if terminated or truncated:
                result.episode_returns.append(episode_return)
                obs, episode_return = _flat(train_env.reset()[0]), 0.0

            if step > cfg.learning_starts and step % every == 0 and len(buffer) >= cfg.batch_size:
                for _ in range(n_updates):
                    update()
            if eval_every and step % eval_every == 0 and step < steps and eval_episodes > 0:
                run_eval(step)
                if eval_env is train_env:  # the evaluation interrupted the training episode
                    obs, episode_return = _flat(train_env.reset()[0]), 0.0

        if eval_episodes > 0:
            run_eval(steps)
        result.env_steps = steps
        result.updates = agent.num_updates - result.offline_updates
        result.wall_time_s = time.perf_counter() - start_time
        result.agent, result.buffer = agent, buffer
        return result
