"""Deterministic evaluation of a policy in parallel envs: success rate (with a Wilson interval), lengths, causes."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import gymnasium as gym
import numpy as np
import torch

from gpayn_policies.agent import SACAgent
from gpayn_policies.policy_obs import PolicyObservation

EVAL_SEED_BASE = 1_000_000
"""Evaluation episodes use seeds EVAL_SEED_BASE + k, disjoint from training and demo seeds."""


def causes_text(outcomes: list[dict]) -> str:
    """How evaluation episodes ended, e.g. "ik_failure:7 success:3" (the metrics' ``eval_causes``)."""
    from collections import Counter

    return " ".join(f"{k}:{v}" for k, v in sorted(Counter(str(o["cause"]) for o in outcomes).items()))


def states_text(outcomes: list[dict]) -> str:
    """One character per evaluation state, 1 = success (the metrics' ``eval_states``)."""
    return "".join("1" if o["success"] else "0" for o in outcomes)


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a success rate (sensible for small n and rates near 0 or 1)."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclass
class EvalResult:
    episodes: int
    success_rate: float
    ci_low: float
    ci_high: float
    mean_length: float
    mean_steps_to_success: float
    mean_return: float
    outcomes: list[dict] = field(default_factory=list)
    trajectories: dict[int, dict[str, np.ndarray]] = field(default_factory=dict, repr=False)
    """Per episode seed (with ``record=True``): the ``states`` seen (the env's 45-d record), the ``actions`` taken and
    ``rewards``, what ``gpayn_data.render`` needs to replay the episode into a video."""

    def to_dict(self, with_outcomes: bool = False) -> dict:
        d = asdict(self)
        d.pop("trajectories")
        if not with_outcomes:
            d.pop("outcomes")
        return d


def evaluate_policy(agent: SACAgent, envs: gym.vector.VectorEnv, episodes: int, obs: PolicyObservation,
                    seed_base: int = EVAL_SEED_BASE, frames: list | None = None, record: bool = False) -> EvalResult:
    """``episodes`` deterministic episodes (seeds ``seed_base + k``) spread over the envs of ``envs``.

    ``envs`` must not auto-reset (``envs.make.vector_env(..., autoreset=False)``): each env that finishes an episode
    is reset with the next seed, so the result depends on the seeds only, not on the number of envs. If ``frames``
    is a list and the envs run in this process, renders of episode 0 (every 10th step) are appended to it.
    ``record`` keeps every episode's states, actions and rewards (``EvalResult.trajectories``; grasping env only).
    """
    from envs.observation import record_vector

    n = envs.num_envs
    slot_episode = np.full(n, -1)
    slot_episode[: min(n, episodes)] = np.arange(min(n, episodes))
    next_episode = min(n, episodes)
    seeds = [seed_base + int(k) if k >= 0 else None for k in slot_episode]
    raw, _ = envs.reset(seed=seeds)
    flat = obs.reset(raw)
    ret, length = np.zeros(n), np.zeros(n, dtype=np.int64)
    outcomes: list[dict] = []
    render_env = envs.envs[0] if frames is not None and hasattr(envs, "envs") else None
    tracks: list[dict[str, list]] = [{"states": [], "actions": [], "rewards": []} for _ in range(n)]
    trajectories: dict[int, dict[str, np.ndarray]] = {}
    while (slot_episode >= 0).any():
        with torch.no_grad():
            action = agent.act(torch.from_numpy(flat), deterministic=True, actor=agent.policy_actor)
            action = action.cpu().numpy()
        if record:
            states = record_vector(raw)
            for i in np.flatnonzero(slot_episode >= 0):
                tracks[i]["states"].append(states[i])
                tracks[i]["actions"].append(action[i].astype(np.float32))
        raw, reward, terminated, truncated, info = envs.step(action)
        if record:
            for i in np.flatnonzero(slot_episode >= 0):
                tracks[i]["rewards"].append(float(reward[i]))
        active = slot_episode >= 0
        ret += np.where(active, reward, 0.0)
        length += active
        if render_env is not None and slot_episode[0] == 0 and length[0] % 10 == 1:
            frames.append(render_env.render())
        done = (terminated | truncated) & active
        flat = obs.step(raw, done)[0]
        if not done.any():
            continue
        reset_mask = np.zeros(n, dtype=bool)
        for i in np.flatnonzero(done):
            success = bool(info["is_success"][i]) if "is_success" in info else False
            cause = str(info["cause"][i]) if "cause" in info else ("truncated" if truncated[i] else "terminated")
            outcomes.append({"seed": seed_base + int(slot_episode[i]), "success": success, "cause": cause,
                             "length": int(length[i]), "return": float(ret[i])})
            if record:
                trajectories[seed_base + int(slot_episode[i])] = {k: np.asarray(v) for k, v in tracks[i].items()}
                tracks[i] = {"states": [], "actions": [], "rewards": []}
            ret[i], length[i] = 0.0, 0
            if next_episode < episodes:
                slot_episode[i], next_episode = next_episode, next_episode + 1
                reset_mask[i] = True
            else:
                slot_episode[i] = -1
        if reset_mask.any():
            seeds = [seed_base + int(slot_episode[i]) if reset_mask[i] else None for i in range(n)]
            raw, _ = envs.reset(seed=seeds, options={"reset_mask": reset_mask})
            flat = np.where(reset_mask[:, None], obs.reset(raw, reset_mask), flat)
    outcomes.sort(key=lambda o: o["seed"])
    wins = [o for o in outcomes if o["success"]]
    lo, hi = wilson_interval(len(wins), episodes)
    return EvalResult(episodes, len(wins) / max(episodes, 1), lo, hi,
                      float(np.mean([o["length"] for o in outcomes])) if outcomes else float("nan"),
                      float(np.mean([o["length"] for o in wins])) if wins else float("nan"),
                      float(np.mean([o["return"] for o in outcomes])) if outcomes else float("nan"), outcomes,
                      trajectories)
