"""The dataset contract: LeRobot feature schema, key names and the state-vector layout, stated once.

Frame t holds the observation before action t and the outcome of that action (``next.*``), LeRobot-style.
The robot (hand joints, end-effector pose, fingertip contacts, the hand's 6-D orientation and the IK target's offset:
32 values) is ``observation.state``; the world (the grasp generator's object estimate, the object's pose in the hand
frame and its height above the table: 13 values) is ``observation.environment_state``, LeRobot's key for the world,
which stock policies (ACT, diffusion) accept as an input when a dataset has no camera. Every element is named
(``envs.observation``). ``next.observation.state`` and ``next.observation.environment_state`` are stored too so the
very last transition of a truncated episode can bootstrap without a following frame. The two concatenated are the
env's *record* (``record``); a policy observation mode picks its elements by name (``ObservationSpec.from_record``).
Per-episode constants are not frame features: they are columns of LeRobot's own per-episode table, ``meta/episodes``
(``gpayn_data.metadata``).
"""

from __future__ import annotations

import numpy as np

from envs import constants as C
from envs.observation import RECORD_NAMES, ROBOT_FIELDS, WORLD_FIELDS
from envs.perception.flare import EMBED_DIM

STATE = "observation.state"
NEXT_STATE = "next.observation.state"
IMAGE = "observation.images.head"
CLIP = "observation.clip"
ACTION = "action"
REWARD = "next.reward"
DONE = "next.done"
TRUNCATED = "next.truncated"
SUCCESS = "next.success"
OBJECT_Z = "complementary_info.object_z"
"""True object height after the step [m] (privileged; for plots and analysis, never a policy input)."""

ENV_STATE = "observation.environment_state"
NEXT_ENV_STATE = "next.observation.environment_state"

STATE_NAMES = [n for f in ROBOT_FIELDS for n in f.names]
"""Layout of ``observation.state`` (32): 9 hand actuators, end-effector pose (6), 5 fingertip contacts, the hand's
6-D orientation, the IK target's offset (6)."""
ENV_STATE_NAMES = [n for f in WORLD_FIELDS for n in f.names]
"""Layout of ``observation.environment_state`` (13): the object centre estimate (3), the object's pose in the hand
frame (9), its height above the table (1)."""
RECORD_LAYOUT = STATE_NAMES + ENV_STATE_NAMES
assert tuple(RECORD_LAYOUT) == RECORD_NAMES, "record() relies on the robot fields coming first"
STATE_INDEX = {n: i for i, n in enumerate(RECORD_LAYOUT)}
"""Element name -> its position in the record (and, for robot elements, in ``observation.state``)."""
LEGACY_STATE_NAMES = STATE_NAMES[:20]
"""Format 2's ``observation.state``: the first 20 elements of today's (joints, cartesian, touch)."""
LEGACY_ENV_STATE_NAMES = ENV_STATE_NAMES[:3]
"""Format 2's ``observation.environment_state``: the object centre estimate."""
ACTION_NAMES = [f"cartesian.d{n}" for n in ("x", "y", "z", "yaw", "pitch", "roll")] + [
    f"joints.d{a}" for a in C.HAND_ACTUATORS]


def state_vector(obs: dict[str, np.ndarray]) -> np.ndarray:
    """The robot part of an env observation, in the ``observation.state`` layout (float32, 32)."""
    return np.concatenate([np.asarray(obs[f.key], dtype=np.float32) for f in ROBOT_FIELDS], axis=-1)


def environment_state_vector(obs: dict[str, np.ndarray]) -> np.ndarray:
    """The world part of an env observation, in the ``observation.environment_state`` layout (float32, 13)."""
    return np.concatenate([np.asarray(obs[f.key], dtype=np.float32) for f in WORLD_FIELDS], axis=-1)


def record(state: np.ndarray, environment_state: np.ndarray) -> np.ndarray:
    """Stored ``observation.state`` (..., 32) + ``observation.environment_state`` (..., 13) -> the record (..., 45),
    from which ``envs.observation.observation_spec(mode).from_record`` takes a policy observation."""
    return np.concatenate([state, environment_state], axis=-1).astype(np.float32, copy=False)


def dataset_features(*, images: bool, clip: bool) -> dict[str, dict]:
    """LeRobot features for a gpayn demonstration dataset."""
    n, m = len(STATE_NAMES), len(ENV_STATE_NAMES)
    feats: dict[str, dict] = {
        STATE: {"dtype": "float32", "shape": (n,), "names": list(STATE_NAMES)},
        ENV_STATE: {"dtype": "float32", "shape": (m,), "names": list(ENV_STATE_NAMES)},
        NEXT_STATE: {"dtype": "float32", "shape": (n,), "names": list(STATE_NAMES)},
        NEXT_ENV_STATE: {"dtype": "float32", "shape": (m,), "names": list(ENV_STATE_NAMES)},
        ACTION: {"dtype": "float32", "shape": (C.ACTION_DIM,), "names": list(ACTION_NAMES)},
        REWARD: {"dtype": "float32", "shape": (1,), "names": None},
        DONE: {"dtype": "bool", "shape": (1,), "names": None},
        TRUNCATED: {"dtype": "bool", "shape": (1,), "names": None},
        SUCCESS: {"dtype": "bool", "shape": (1,), "names": None},
        OBJECT_Z: {"dtype": "float32", "shape": (1,), "names": None},
    }
    if images:
        feats[IMAGE] = {"dtype": "video", "shape": (C.CAMERA_HEIGHT, C.CAMERA_WIDTH, 3),
                        "names": ["height", "width", "channels"]}
    if clip:
        feats[CLIP] = {"dtype": "float32", "shape": (EMBED_DIM,), "names": None}
    return feats


def task_text(object_name: str) -> str:
    return f"grasp the {object_name}"
