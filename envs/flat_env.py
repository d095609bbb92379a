"""``gpayn/ICubGraspFlat-v0``: the iCub grasping world with the flat policy observation, for offline-RL libraries.

Minari, d3rlpy and torchrl want a ``Box`` observation. Gymnasium's ``FlattenObservation`` would sort the Dict keys and
scramble our layout, so this env flattens with ``envs.observation.observation_spec(obs_mode)``: the very vector our
own policies take (``state``: 42 values, ``proprio``: 23), the same one the Minari export stores
(``gpayn_data.export_minari``). It is a plain ``gymnasium.Env`` holding an ``ICubGraspEnv``, not a wrapper, because
d3rlpy's ``get_minari`` rebuilds the env from ``env.unwrapped`` (a wrapper would be peeled off).

The episode cap is the constructor's ``max_episode_steps`` (the inner env ends an episode there with its timeout
reward, as in collection); the registered spec adds a ``TimeLimit`` at the same step. ``gym.make(FLAT_ENV_ID,
max_episode_steps=N)`` sets only Gymnasium's ``TimeLimit``; give the env the cap too (a spec written by the export
carries both).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from envs import constants as C
from envs.errors import InvalidChoiceError
from envs.observation import observation_spec

FLAT_ENV_ID = "gpayn/ICubGraspFlat-v0"
FLAT_MODES = ("state", "proprio")
"""Observation modes with a flat vector from the record alone (``vision`` needs the CLIP/Flare stack)."""


class ICubGraspFlatEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": round(1 / (C.TIMESTEP * C.N_SUBSTEPS))}

    def __init__(self, object: str = "004_sugar_box", grasp_generator: str = "true_pose", obs_mode: str = "state",
                 max_episode_steps: int = C.MAX_EPISODE_STEPS, object_mass: float | None = None,
                 rotation: bool = True, reward: str = "paper", render_mode: str | None = None) -> None:
        from envs import ICubGraspEnv

        if obs_mode not in FLAT_MODES:
            raise InvalidChoiceError("flat observation mode", obs_mode, FLAT_MODES)
        self.icub = ICubGraspEnv(object=object, object_mass=object_mass, grasp_generator=grasp_generator,
                                 obs_mode=obs_mode, max_episode_steps=max_episode_steps, rotation=rotation,
                                 reward=reward, render_mode=render_mode)
        self.obs_spec = observation_spec(obs_mode)  # type: ignore[arg-type]
        self.observation_space = self.obs_spec.box_space()
        self.action_space = self.icub.action_space
        self.render_mode = render_mode

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        obs, info = self.icub.reset(seed=seed, options=options)
        return self.obs_spec.flatten(obs), info

    def step(self, action: np.ndarray):
        obs, reward, terminated, truncated, info = self.icub.step(action)
        return self.obs_spec.flatten(obs), reward, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        return self.icub.render()

    def close(self) -> None:
        self.icub.close()


if FLAT_ENV_ID not in gym.registry:
    gym.register(id=FLAT_ENV_ID, entry_point="envs.flat_env:ICubGraspFlatEnv", max_episode_steps=C.MAX_EPISODE_STEPS)
