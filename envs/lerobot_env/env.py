"""The iCub grasping world as LeRobot's evaluation loop expects an env: ``agent_pos``, ``environment_state`` and
``pixels`` observations, ``info["is_success"]``, ``_max_episode_steps`` and ``render()``.

LeRobot 0.4.4 contract (``lerobot.envs.utils.preprocess_observation``, ``lerobot_eval.rollout``): ``agent_pos`` becomes
``observation.state``, ``environment_state`` becomes ``observation.environment_state`` and ``pixels[cam]`` (uint8
HWC) becomes ``observation.images.<cam>``; success is read from ``final_info["is_success"]``; the step cap from the
``_max_episode_steps`` of a ``TimeLimit``; videos from ``render()``; a task string from the *outermost* env's
``task_description`` (Gymnasium wrappers do not forward attributes, hence one class here, outermost).

The observation is exactly what ``gpayn_data`` stores per frame: ``agent_pos`` is the record's robot fields
(``envs.observation.ROBOT_FIELDS``, the layout of ``observation.state``), ``environment_state`` its world fields
(``WORLD_FIELDS``, ``observation.environment_state``) and ``pixels["head"]`` the head camera image the collector
stores as ``observation.images.head`` (tested frame for frame against a collected dataset).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from envs import constants as C
from envs.errors import GpaynError
from envs.observation import ROBOT_FIELDS, WORLD_FIELDS

LEROBOT_ENV_ID = "gpayn/ICubGraspLeRobot-v0"
OBS_TYPES = ("state", "pixels_state")
"""``state``: ``agent_pos`` + ``environment_state``; ``pixels_state``: both plus the head camera (``pixels.head``)."""
CAMERA = "head"
BLANK_FRAME_SIZE = 64
"""Side of the blank square ``render()`` returns with ``videos=False`` (a size every video codec takes)."""


class LeRobotEnvError(GpaynError):
    """A bad option of the LeRobot env, in one line. Not a ``ValueError`` on purpose: LeRobot's config parser
    (draccus) would bury a ``ValueError`` from ``__post_init__`` under "Couldn't instantiate class ..."; this one
    reaches the user as it is. It takes the message alone: Gymnasium's ``make`` re-raises an env constructor's error
    as ``type(e)(message)``."""


def task_text(object_name: str) -> str:
    """The task string of an episode: the same as the datasets' ``task`` (``gpayn_data.features.task_text``)."""
    return f"grasp the {object_name}"


def _box(fields: tuple) -> gym.spaces.Box:
    low = np.array([f.low for f in fields for _ in f.names], dtype=np.float32)
    high = np.array([f.high for f in fields for _ in f.names], dtype=np.float32)
    return gym.spaces.Box(low, high, dtype=np.float32)


def _vector(obs: dict[str, np.ndarray], fields: tuple) -> np.ndarray:
    return np.concatenate([np.asarray(obs[f.key], dtype=np.float32) for f in fields])


class ICubLeRobotEnv(gym.wrappers.TimeLimit):
    """``ICubGraspEnv`` with LeRobot's observation keys, capped at ``max_episode_steps`` (the inner env ends its
    episodes at the same step, with its own timeout reward, as in collection)."""

    def __init__(self, env: gym.Env, max_episode_steps: int, *, pixels: bool, videos: bool = True,
                 episode_log: str | Path | None = None) -> None:
        super().__init__(env, max_episode_steps)
        self.pixels, self.videos = pixels, videos
        self.episode_log = None if episode_log is None else Path(episode_log)
        self._episode: dict[str, Any] | None = None
        """The episode in flight (for ``episode_log``): its reset seed, length and return so far."""
        spaces: dict[str, gym.Space] = {"agent_pos": _box(ROBOT_FIELDS), "environment_state": _box(WORLD_FIELDS)}
        if pixels:
            image = gym.spaces.Box(0, 255, (C.CAMERA_HEIGHT, C.CAMERA_WIDTH, 3), np.uint8)
            spaces["pixels"] = gym.spaces.Dict({CAMERA: image})
        self.observation_space = gym.spaces.Dict(spaces)
        self.task = task_text(env.unwrapped.object.name)
        self.task_description = self.task

    def observation(self, obs: dict[str, np.ndarray]) -> dict[str, Any]:
        out: dict[str, Any] = {"agent_pos": _vector(obs, ROBOT_FIELDS),
                               "environment_state": _vector(obs, WORLD_FIELDS)}
        if self.pixels:
            out["pixels"] = {CAMERA: obs["image"]}
        return out

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = super().reset(seed=seed, options=options)
        self._episode = {"seed": None if seed is None else int(seed), "length": 0, "return": 0.0}
        return self.observation(obs), info

    def step(self, action: np.ndarray):
        obs, reward, terminated, truncated, info = super().step(action)
        if self.episode_log is not None and self._episode is not None:
            self._log_step(float(reward), terminated or truncated, info)
        return self.observation(obs), float(reward), terminated, truncated, info

    def _log_step(self, reward: float, done: bool, info: dict[str, Any]) -> None:
        episode = self._episode
        episode["length"] += 1
        episode["return"] += reward
        if done:  # a vector env's seedless autoreset that is never stepped logs nothing
            episode.update(success=bool(info.get("is_success", False)), cause=str(info.get("cause", "")))
            with self.episode_log.open("a") as f:
                f.write(json.dumps(episode) + "\n")
            self._episode = None

    def render(self) -> np.ndarray | None:
        if not self.videos:
            return np.zeros((BLANK_FRAME_SIZE, BLANK_FRAME_SIZE, 3), dtype=np.uint8)
        return super().render()


def make_lerobot_env(object: str = "004_sugar_box", grasp_generator: str = "superquadric",
                     obs_type: str = "state", episode_length: int = C.MAX_EPISODE_STEPS,
                     render_mode: str | None = "rgb_array", object_mass: float | None = None,
                     rotation: bool = True, reward: str = "paper", videos: bool = True,
                     episode_log: str | None = None) -> ICubLeRobotEnv:
    """The entry point of ``gpayn/ICubGraspLeRobot-v0`` (``gym.make`` passes the registered kwargs here)."""
    from envs import ICubGraspEnv

    if obs_type not in OBS_TYPES:
        raise LeRobotEnvError(f"unknown obs_type {obs_type!r}; valid choices: {', '.join(OBS_TYPES)}")
    try:
        env = ICubGraspEnv(object=object, object_mass=object_mass, grasp_generator=grasp_generator,
                           obs_mode="state", include_images=obs_type == "pixels_state", render_mode=render_mode,
                           max_episode_steps=episode_length, rotation=rotation, reward=reward)
    except (GpaynError, ValueError) as exc:
        raise LeRobotEnvError(" ".join(str(exc).split())) from None
    return ICubLeRobotEnv(env, episode_length, pixels=obs_type == "pixels_state", videos=videos,
                          episode_log=episode_log)
