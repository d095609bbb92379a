"""The dataset contract: LeRobot feature schema, key names and the state-vector layout, stated once.

Frame t holds the observation before action t and the outcome of that action (``next.*``), LeRobot-style.
The robot (hand joints, end-effector pose, fingertip contacts: 20 values) is ``observation.state``; the grasp
generator's object estimate (3 values) is ``observation.environment_state``, LeRobot's key for the world, which stock
policies (ACT, diffusion) accept as an input when a dataset has no camera. ``next.observation.state`` and
``next.observation.environment_state`` are stored too so the very last transition of a truncated episode can
bootstrap without a following frame. The policy's 23-d observation (``envs.observation.STATE_SPEC``) is the two
concatenated (``policy_state``). Per-episode constants are not frame features: they are columns of LeRobot's own
per-episode table, ``meta/episodes`` (``gpayn_data.metadata``).
"""

from __future__ import annotations

import numpy as np

from envs import constants as C
from envs.observation import STATE_SPEC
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

ENV_FIELDS = ("object_center",)
"""The fields of ``STATE_SPEC`` that describe the world, not the robot: stored as ``observation.environment_state``."""
ROBOT_FIELDS = tuple(k for k in STATE_SPEC.keys if k not in ENV_FIELDS)
POLICY_STATE_NAMES = list(STATE_SPEC.names)
"""The policy's 23-d state observation: ``observation.state`` followed by ``observation.environment_state``."""
STATE_SLICES = STATE_SPEC.slices
"""Field -> slice of the policy state (the robot fields come first, so they hold for ``observation.state`` too)."""
STATE_NAMES = [n for k in ROBOT_FIELDS for n in STATE_SPEC.names[STATE_SLICES[k]]]
"""Layout of ``observation.state``: 9 hand actuators, end-effector pose (6), 5 fingertip contacts."""
ENV_STATE_NAMES = [n for k in ENV_FIELDS for n in STATE_SPEC.names[STATE_SLICES[k]]]
"""Layout of ``observation.environment_state``: the grasp generator's object centre estimate (x, y, z)."""
assert POLICY_STATE_NAMES == STATE_NAMES + ENV_STATE_NAMES, "policy_state relies on the robot fields coming first"
ACTION_NAMES = [f"cartesian.d{n}" for n in ("x", "y", "z", "yaw", "pitch", "roll")] + [
    f"joints.d{a}" for a in C.HAND_ACTUATORS]



def state_vector(obs: dict[str, np.ndarray]) -> np.ndarray:
    """The robot part of an env observation, in the ``observation.state`` layout (float32, 20)."""
    return np.concatenate([np.asarray(obs[k], dtype=np.float32) for k in ROBOT_FIELDS], axis=-1)


def environment_state_vector(obs: dict[str, np.ndarray]) -> np.ndarray:
    """The world part of an env observation, in the ``observation.environment_state`` layout (float32, 3)."""
    return np.concatenate([np.asarray(obs[k], dtype=np.float32) for k in ENV_FIELDS], axis=-1)


def policy_state(state: np.ndarray, environment_state: np.ndarray) -> np.ndarray:
    """Stored ``observation.state`` (..., 20) + ``observation.environment_state`` (..., 3) -> the policy's (..., 23)."""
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
