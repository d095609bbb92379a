"""The dataset contract: LeRobot feature schema, key names and the state-vector layout, stated once.

Frame t holds the observation before action t and the outcome of that action (``next.*``), LeRobot-style.
``next.observation.state`` is stored too so the very last transition of a truncated episode can bootstrap without
a following frame. Per-episode constants are frame features (``episode.*``) so every LeRobot tool keeps them.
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

STATE_NAMES = list(STATE_SPEC.names)
"""Layout of ``observation.state`` (``envs.observation``): 9 hand actuators, end-effector pose, 5 fingertip
contacts, object centre."""
STATE_SLICES = STATE_SPEC.slices
ACTION_NAMES = [f"cartesian.d{n}" for n in ("x", "y", "z", "yaw", "pitch", "roll")] + [
    f"joints.d{a}" for a in C.HAND_ACTUATORS]

EPISODE_STRINGS = ("episode.object", "episode.grasp_generator", "episode.cause")
EPISODE_VECTORS = {
    "episode.success": ("bool", 1),
    "episode.seed": ("int64", 1),
    "episode.length": ("int64", 1),
    "episode.return": ("float32", 1),
    "episode.grasp_pose": ("float32", 7),
    "episode.pregrasp_position": ("float32", 3),
    "episode.object_init_pose": ("float32", 7),
}
"""Per-episode constants (value, dtype, size); grasp pose = position (3) + quaternion w, x, y, z (4)."""


def state_vector(obs: dict[str, np.ndarray]) -> np.ndarray:
    """Flatten an env observation into the ``observation.state`` layout (float32, 23)."""
    return STATE_SPEC.flatten(obs)


def dataset_features(*, images: bool, clip: bool) -> dict[str, dict]:
    """LeRobot features for a gpayn demonstration dataset."""
    n = len(STATE_NAMES)
    feats: dict[str, dict] = {
        STATE: {"dtype": "float32", "shape": (n,), "names": list(STATE_NAMES)},
        NEXT_STATE: {"dtype": "float32", "shape": (n,), "names": list(STATE_NAMES)},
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
    for key in EPISODE_STRINGS:
        feats[key] = {"dtype": "string", "shape": (1,), "names": None}
    for key, (dtype, size) in EPISODE_VECTORS.items():
        feats[key] = {"dtype": dtype, "shape": (size,), "names": None}
    return feats


def task_text(object_name: str) -> str:
    return f"grasp the {object_name}"
