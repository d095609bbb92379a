"""A tiny Box env whose every 5th step "diverges" (``info["cause"] = "sim_unstable"``, truncated), like a MuJoCo
step that blew up and was reset: the training loop must not store that transition. Used as
``--env tests.gpayn_policies.diverging_env:Diverging-v0`` (gymnasium imports this module in each env process)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np


class DivergingEnv(gym.Env):
    observation_space = gym.spaces.Box(-10.0, 10.0, (3,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(3, np.float32), {}

    def step(self, action):
        self.t += 1
        diverged = self.t == 5
        obs = np.full(3, 99.0 if diverged else self.t, np.float32).clip(-10, 10)
        info = {"cause": "sim_unstable" if diverged else "running", "is_success": False}
        return obs, 0.0, False, diverged, info


if "Diverging-v0" not in gym.registry:
    gym.register("Diverging-v0", entry_point=DivergingEnv)
