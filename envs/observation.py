"""The observation layout, stated once: from it come the names, spaces, dataset features and every policy input.

The env returns a Dict observation whose fields are the *record*: everything a dataset stores, in this order (45
values; the robot fields first, stored as ``observation.state``, then the world, ``observation.environment_state``)::

    joints (9) | cartesian (6) | touch (5) | hand_rotation (6) | ik_target (6)        robot, 32
    object_center (3) | object_pose (9) | object_height (1)                            world, 13

A policy observation mode picks named elements of the record (and, in ``vision`` mode, appends the Flare stack):

- ``state`` (42, the CPU budget's default): a Markov state. The hand's position and its orientation as the 6-D
  rotation form (the first two columns of the rotation matrix: continuous, never wraps, unlike the paper's
  yaw/pitch/roll), the 9 finger actuators, the 5 contacts, the IK target's offset from the measured hand pose (the
  IK failure that ends an episode depends on it), the grasp generator's object centre, and what the head camera would
  show: the object's current pose in the hand frame (position + 6-D rotation) and its height above the table. The
  object pose is the CPU budget's stand-in for the camera: it is privileged simulator state, not a perception output.
- ``proprio`` (23): the paper's non-visual components alone (joints, end-effector pose as x, y, z, yaw, pitch, roll,
  contacts, object centre), the layout every run before format 3 trained on; kept for the ablation.
- ``vision`` (23 + 2560): ``proprio`` followed by the CLIP/Flare stack of the head camera, the paper's 2583 inputs.

``flatten`` works on single observations and on batches (leading axes): one ``np.concatenate`` of the record and one
index, so the vector envs, the evaluation and the dataset code share it; ``from_record`` does the same for a stored
record (``observation.state`` followed by ``observation.environment_state``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Literal

import gymnasium as gym
import numpy as np

from envs import constants as C
from envs.perception.flare import FLARE_DIM

ObsMode = Literal["state", "proprio", "vision"]
OBS_MODES: tuple[str, ...] = ("state", "proprio", "vision")

_ROT6D = ("r00", "r10", "r20", "r01", "r11", "r21")
"""The 6-D rotation form: the first two columns of the rotation matrix, column by column."""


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


ROBOT_FIELDS = (
    ObsField("joints", tuple(f"joints.{a}" for a in C.HAND_ACTUATORS)),
    ObsField("cartesian", tuple(f"cartesian.{n}" for n in ("x", "y", "z", "yaw", "pitch", "roll"))),
    ObsField("touch", tuple(f"touch.{f}" for f in C.FINGERS), 0.0, 1.0),
    ObsField("hand_rotation", tuple(f"hand_rotation.{n}" for n in _ROT6D), -1.0, 1.0),
    ObsField("ik_target", tuple(f"ik_target.{n}" for n in ("dx", "dy", "dz", "rx", "ry", "rz"))),
)
"""The robot: finger actuators, end-effector pose (the paper's x, y, z, yaw, pitch, roll), fingertip contacts, the
hand's orientation in the 6-D form (world frame), and the IK target minus the measured hand pose (position [m] and
rotation vector [rad] of R_target R_hand^T, both in the world frame, the frame the Cartesian actions act in)."""
WORLD_FIELDS = (
    ObsField("object_center", tuple(f"object_center.{n}" for n in ("x", "y", "z"))),
    ObsField("object_pose", tuple(f"object_pose.{n}" for n in ("x", "y", "z", *_ROT6D))),
    ObsField("object_height", ("object_height",)),
)
"""The world: the grasp generator's object centre estimate (constant per episode), the object's current pose in the
hand frame (position [m] and 6-D rotation) and the height of its frame above the table top [m]."""
RECORD_FIELDS = ROBOT_FIELDS + WORLD_FIELDS
RECORD_NAMES: tuple[str, ...] = tuple(n for f in RECORD_FIELDS for n in f.names)
ROBOT_NAMES: tuple[str, ...] = tuple(n for f in ROBOT_FIELDS for n in f.names)
WORLD_NAMES: tuple[str, ...] = tuple(n for f in WORLD_FIELDS for n in f.names)
FLARE_FIELD = ObsField("flare", tuple(f"flare.{i}" for i in range(FLARE_DIM)))
"""CLIP ViT-B/32 embeddings of the head camera at t, t-1, t-2 combined Flare-style (vision mode only)."""

PROPRIO_NAMES: tuple[str, ...] = (*ROBOT_FIELDS[0].names, *ROBOT_FIELDS[1].names, *ROBOT_FIELDS[2].names,
                                  *WORLD_FIELDS[0].names)
"""The paper's non-visual inputs, in the order every pre-format-3 policy used (23)."""
STATE_NAMES: tuple[str, ...] = (
    *ROBOT_FIELDS[0].names, "cartesian.x", "cartesian.y", "cartesian.z", *ROBOT_FIELDS[3].names,
    *ROBOT_FIELDS[2].names, *ROBOT_FIELDS[4].names, *(n for f in WORLD_FIELDS for n in f.names))
"""The Markov state (42): everything in the record but the wrapping yaw/pitch/roll."""
_MODE_NAMES = {"state": STATE_NAMES, "proprio": PROPRIO_NAMES, "vision": PROPRIO_NAMES}


def record_vector(obs: dict[str, np.ndarray]) -> np.ndarray:
    """Dict observation (each value (..., size)) -> the record (..., 45): what a dataset stores, in its order."""
    return np.concatenate([np.asarray(obs[f.key], dtype=np.float32) for f in RECORD_FIELDS], axis=-1)


@dataclass(frozen=True)
class ObservationSpec:
    """The flat policy observation of one mode: named elements of the record, then (vision) the Flare stack."""

    mode: ObsMode
    record_names: tuple[str, ...]
    """The elements of the record this mode uses, in policy order."""
    flare: bool = False

    @property
    def dim(self) -> int:
        return len(self.record_names) + (FLARE_DIM if self.flare else 0)

    @property
    def keys(self) -> tuple[str, ...]:
        """The Dict observation keys ``flatten`` reads."""
        return tuple(f.key for f in RECORD_FIELDS) + (("flare",) if self.flare else ())

    @property
    def names(self) -> tuple[str, ...]:
        return self.record_names + (FLARE_FIELD.names if self.flare else ())

    @property
    def index(self) -> np.ndarray:
        """Positions of ``record_names`` in the record."""
        return record_index(self.record_names)

    def dict_space(self, include_images: bool = False) -> gym.spaces.Dict:
        """The env's Dict observation space: the whole record (plus Flare, plus the raw head image when asked for)."""
        spaces: dict[str, gym.Space] = {f.key: f.space() for f in RECORD_FIELDS}
        if self.flare:
            spaces["flare"] = FLARE_FIELD.space()
        if include_images:
            spaces["image"] = gym.spaces.Box(0, 255, (C.CAMERA_HEIGHT, C.CAMERA_WIDTH, 3), np.uint8)
        return gym.spaces.Dict(spaces)

    def box_space(self) -> gym.spaces.Box:
        """The flat policy observation space."""
        lo = {n: f.low for f in RECORD_FIELDS for n in f.names}
        hi = {n: f.high for f in RECORD_FIELDS for n in f.names}
        low = np.array([lo[n] for n in self.record_names] + [-np.inf] * (self.dim - len(self.record_names)))
        high = np.array([hi[n] for n in self.record_names] + [np.inf] * (self.dim - len(self.record_names)))
        return gym.spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)

    def from_record(self, record: np.ndarray, flare: np.ndarray | None = None) -> np.ndarray:
        """A record (..., 45) (+ Flare (..., 2560) in vision mode) -> the policy observation (..., dim)."""
        out = np.asarray(record, dtype=np.float32)[..., self.index]
        if self.flare:
            if flare is None:
                raise ValueError("vision observations need the Flare stack")
            out = np.concatenate([out, np.asarray(flare, dtype=np.float32)], axis=-1)
        return out

    def flatten(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """Dict observation (each value (..., size)) -> flat float32 (..., dim), in the spec's order."""
        return self.from_record(record_vector(obs), obs.get("flare") if self.flare else None)


@cache
def record_index(names: tuple[str, ...], layout: tuple[str, ...] = RECORD_NAMES) -> np.ndarray:
    """Positions of ``names`` in ``layout`` (a ``ValueError`` naming the missing ones)."""
    where = {n: i for i, n in enumerate(layout)}
    missing = [n for n in names if n not in where]
    if missing:
        raise ValueError(f"{len(missing)} observation elements are not in the layout: {', '.join(missing[:6])}")
    return np.array([where[n] for n in names], dtype=np.int64)


@cache
def observation_spec(mode: ObsMode = "state") -> ObservationSpec:
    """The spec of ``mode`` ("state": 42 values, "proprio": 23, "vision": 23 + 2560)."""
    if mode not in OBS_MODES:
        raise ValueError(f"unknown observation mode {mode!r}; valid choices: {', '.join(OBS_MODES)}")
    return ObservationSpec(mode, _MODE_NAMES[mode], flare=mode == "vision")


def mode_of_names(names: list[str] | tuple[str, ...]) -> ObsMode | None:
    """The mode whose policy inputs are exactly ``names`` (a checkpoint's ``obs_names``), or None."""
    for mode in OBS_MODES:
        if tuple(names) == observation_spec(mode).names:
            return mode  # type: ignore[return-value]
    return None


STATE_SPEC = observation_spec("state")
"""The 42-d Markov state observation (the CPU budget's)."""
