"""Scripted demonstrator: approach, adaptive finger closing, lift, as an explicit three-stage state machine.

It starts where every episode starts (the 5 cm pre-grasp pose) and emits ordinary env actions in policy space
[-1, 1], so its episodes are ordinary transitions:

- ``approach``: ``approach_steps`` straight-line steps from the pre-grasp pose to the grasp pose (plus an optional
  overshoot; the reference overshot 5 cm, we default to 1 cm so the palm settles on the object without shoving it);
- ``close``: ``close_steps`` steps of a linear ramp from open to closed for each finger actuator, each target capped
  ``lead`` (4 % of the range) ahead of the measured position, so blocked fingers keep a bounded squeeze and free
  fingers go on. The thumb opposition ramps towards ``thumb_oppose_target`` instead of staying at its maximum (the
  reference's tuple bug froze it);
- ``lift``: +2 mm per step in z with the last closing action held, until the episode ends.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from envs import constants as C
from envs.icub_grasp_env import ACTION_SCALE, ICubGraspEnv


@dataclass
class DemoConfig:
    approach_steps: int = 50
    """Waypoints from the 5 cm pre-grasp to the grasp pose (with the 50 reset steps: the paper's 100)."""
    overshoot: float = 0.01
    """Extra travel past the grasp pose along the approach line [m]."""
    close_steps: int = 500
    """Length of the finger-closing ramp [env steps]."""
    lead: float = 0.04
    """Cap of each finger target ahead of its measured position [fraction of the actuator range]."""
    lift_per_step: float = 0.002
    """Lift speed [m per env step]."""
    thumb_oppose_target: float = 1.2
    """Final thumb opposition [rad] the ramp moves to (from its opened-out start at the maximum)."""


class ScriptedDemonstrator:
    """Call ``reset(env)`` after ``env.reset()``, then ``act(obs)`` each step."""

    def __init__(self, config: DemoConfig | None = None) -> None:
        self.config = config or DemoConfig()

    def reset(self, env: ICubGraspEnv) -> None:
        p = env.proposal
        if p is None:
            raise RuntimeError("reset the env before the demonstrator")
        cfg = self.config
        start = p.pregrasp_position()
        end = p.position - cfg.overshoot * p.approach
        self._approach_delta = (end - start) / cfg.approach_steps
        lo, hi = env._hand_lo, env._hand_hi
        self._open = lo.copy()
        self._closed = hi.copy()
        k = C.HAND_ACTUATORS.index("r_thumb_oppose")
        self._open[k], self._closed[k] = hi[k], cfg.thumb_oppose_target
        self._range = np.abs(hi - lo)
        self.stage, self._k = "approach", 0
        self._hold = np.zeros(len(C.HAND_ACTUATORS))

    def _to_policy(self, delta: np.ndarray) -> np.ndarray:
        return (delta / ACTION_SCALE).astype(np.float32)

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        cfg = self.config
        delta = np.zeros(C.ACTION_DIM)
        if self.stage == "approach":
            delta[:3] = self._approach_delta
            self._k += 1
            if self._k >= cfg.approach_steps:
                self.stage, self._k = "close", 0
        elif self.stage == "close":
            self._k += 1
            q = obs["joints"].astype(np.float64)
            ramp = self._open + (self._closed - self._open) * self._k / cfg.close_steps
            sign = np.sign(self._closed - self._open)
            capped = np.where(sign >= 0, np.minimum(ramp, q + cfg.lead * self._range),
                              np.maximum(ramp, q - cfg.lead * self._range))
            self._hold = capped - q
            delta[6:] = self._hold
            if self._k >= cfg.close_steps:
                self.stage = "lift"
        else:
            delta[2] = cfg.lift_per_step
            delta[6:] = self._hold
        return np.clip(self._to_policy(delta), -1.0, 1.0)


def run_episode(env: ICubGraspEnv, demo: ScriptedDemonstrator, seed: int | None = None):
    """Roll out one demonstration; returns (transitions list of (obs, action, reward, terminated, truncated, info),
    reset info)."""
    obs, reset_info = env.reset(seed=seed)
    demo.reset(env)
    out = []
    while True:
        action = demo.act(obs)
        next_obs, reward, terminated, truncated, info = env.step(action)
        out.append((obs, action, reward, terminated, truncated, info))
        obs = next_obs
        if terminated or truncated:
            return out, reset_info
