"""The observation layout, stated once: from it come the names, slices, spaces, dataset features and policy input.

The env returns a Dict observation; policies and datasets use one flat float32 vector whose order is fixed here:

    joints (9) | cartesian (6) | touch (5) | object_center (3) [| flare (2560) in vision mode]

The first 23 values are ``observation.state`` of the datasets; in vision mode the Flare stack of CLIP embeddings
follows, i.e. the paper's 2583 policy inputs. ``flatten`` works on single observations and on batches (leading
axes) with one ``np.concatenate``, so the vector envs, the evaluation and the dataset code share it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Literal

import gymnasium as gym
import numpy as np

from envs import constants as C
from envs.perception.flare import FLARE_DIM

ObsMode = Literal["state", "vision"]
OBS_MODES: tuple[str, ...] = ("state", "vision")


@dataclass(frozen=True)
class ObsField:
    """One key of the Dict observation: its per-element names and value bounds."""

    key: str
    names: tuple[str, ...]
    low: float = -np.inf
    high: float = np.inf

    @property
    def size(self) -> int:
        return len(self.names)

    def space(self) -> gym.spaces.Box:
        return gym.spaces.Box(self.low, self.high, (self.size,), np.float32)


STATE_FIELDS = (
    ObsField("joints", tuple(f"joints.{a}" for a in C.HAND_ACTUATORS)),
    ObsField("cartesian", tuple(f"cartesian.{n}" for n in ("x", "y", "z", "yaw", "pitch", "roll"))),
    ObsField("touch", tuple(f"touch.{f}" for f in C.FINGERS), 0.0, 1.0),
    ObsField("object_center", tuple(f"object_center.{n}" for n in ("x", "y", "z"))),
)
"""Robot proprioception, fingertip contacts and the grasp generator's object estimate, in policy order (datasets store
the robot fields as ``observation.state`` and ``object_center`` as ``observation.environment_state``)."""
FLARE_FIELD = ObsField("flare", tuple(f"flare.{i}" for i in range(FLARE_DIM)))
"""CLIP ViT-B/32 embeddings of the head camera at t, t-1, t-2 combined Flare-style (vision mode only)."""


@dataclass(frozen=True)
class ObservationSpec:
    """The flat policy observation of one mode: ordered fields and everything derived from them."""

    mode: ObsMode
    fields: tuple[ObsField, ...]

    @property
    def dim(self) -> int:
        return sum(f.size for f in self.fields)

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(f.key for f in self.fields)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(n for f in self.fields for n in f.names)

    @property
    def slices(self) -> dict[str, slice]:
        out, start = {}, 0
        for f in self.fields:
            out[f.key] = slice(start, start + f.size)
            start += f.size
        return out

    def dict_space(self, include_images: bool = False) -> gym.spaces.Dict:
        """The env's Dict observation space (plus the raw head image when asked for)."""
        spaces: dict[str, gym.Space] = {f.key: f.space() for f in self.fields}
        if include_images:
            spaces["image"] = gym.spaces.Box(0, 255, (C.CAMERA_HEIGHT, C.CAMERA_WIDTH, 3), np.uint8)
        return gym.spaces.Dict(spaces)

    def box_space(self) -> gym.spaces.Box:
        """The flat policy observation space."""
        low = np.concatenate([np.full(f.size, f.low, np.float32) for f in self.fields])
        high = np.concatenate([np.full(f.size, f.high, np.float32) for f in self.fields])
        return gym.spaces.Box(low, high, dtype=np.float32)

    def flatten(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """Dict observation (each value (..., size)) -> flat float32 (..., dim), in the spec's order."""
        return np.concatenate([np.asarray(obs[k], dtype=np.float32) for k in self.keys], axis=-1)


@cache
def observation_spec(mode: ObsMode = "state") -> ObservationSpec:
    """The spec of ``mode`` ("state": 23 values, "vision": 23 + 2560)."""
    if mode not in OBS_MODES:
        raise ValueError(f"unknown observation mode {mode!r}; valid choices: {', '.join(OBS_MODES)}")
    return ObservationSpec(mode, STATE_FIELDS + ((FLARE_FIELD,) if mode == "vision" else ()))


STATE_SPEC = observation_spec("state")
"""The 23-d state observation of the env and the policies; a dataset stores it split in two (``gpayn_data.features``:
``observation.state`` + ``observation.environment_state``)."""
