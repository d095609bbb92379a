"""Deterministic evaluation of a policy on the grasping env: success rate (with a Wilson interval), lengths."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
import torch

from gpayn_policies.agent import SACAgent
from gpayn_policies.observation import ObsMode, flatten

EVAL_SEED_BASE = 1_000_000
"""Evaluation episodes use seeds EVAL_SEED_BASE + k, disjoint from training and demo seeds."""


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

    def to_dict(self, with_outcomes: bool = False) -> dict:
        d = asdict(self)
        if not with_outcomes:
            d.pop("outcomes")
        return d


def evaluate_policy(agent: SACAgent, env, episodes: int, mode: ObsMode, seed_base: int = EVAL_SEED_BASE,  # noqa: ANN001
                    frames: list | None = None) -> EvalResult:
    """Run ``episodes`` deterministic episodes; if ``frames`` is a list, the first episode's renders go into it."""
    outcomes = []
    for k in range(episodes):
        obs, _ = env.reset(seed=seed_base + k)
        ret, length, done, info = 0.0, 0, False, {}
        while not done:
            with torch.no_grad():
                action = agent.act(torch.from_numpy(flatten(obs, mode)), deterministic=True).cpu().numpy()
            obs, reward, terminated, truncated, info = env.step(action)
            ret += float(reward)
            length += 1
            done = terminated or truncated
            if frames is not None and k == 0 and length % 25 == 1:
                frames.append(env.render())
        outcomes.append({"seed": seed_base + k, "success": bool(info.get("is_success")), "cause": info.get("cause"),
                         "length": length, "return": ret})
    wins = [o for o in outcomes if o["success"]]
    lo, hi = wilson_interval(len(wins), episodes)
    return EvalResult(episodes, len(wins) / max(episodes, 1), lo, hi,
                      float(np.mean([o["length"] for o in outcomes])) if outcomes else float("nan"),
                      float(np.mean([o["length"] for o in wins])) if wins else float("nan"),
                      float(np.mean([o["return"] for o in outcomes])) if outcomes else float("nan"), outcomes)
