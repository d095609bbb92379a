"""The policy's flat observation vector, built the same way from env observations and from dataset frames.

``state`` mode: ``observation.state`` (23: hand joints, end-effector pose, touch, object centre).
``vision`` mode: those 23 values followed by the 2560-d Flare stack of CLIP embeddings, i.e. the paper's 2583 inputs.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from envs.perception.clip_flare import EMBED_DIM, FLARE_DIM
from gpayn_data.features import STATE_NAMES, state_vector

ObsMode = Literal["state", "vision"]


def obs_dim(mode: ObsMode) -> int:
    return len(STATE_NAMES) + (FLARE_DIM if mode == "vision" else 0)


def flatten(obs: dict[str, np.ndarray], mode: ObsMode) -> np.ndarray:
    """Env observation dict -> policy vector (float32)."""
    state = state_vector(obs)
    return np.concatenate([state, obs["flare"]]).astype(np.float32) if mode == "vision" else state


def flare_from_embeddings(clip: np.ndarray, episode_start: np.ndarray) -> np.ndarray:
    """Flare stacks (N, 2560) from per-frame embeddings (N, 512) of concatenated episodes, column-wise.

    Uses the env's rule: at an episode's first frame f_{t-1} = f_{t-2} = f_t (differences zero), at its second
    f_{t-2} = f_{t-1}.
    """
    n = len(clip)
    idx = np.arange(n)
    start = np.maximum.accumulate(np.where(episode_start, idx, 0))
    prev1 = np.maximum(idx - 1, start)
    prev2 = np.maximum(idx - 2, start)
    f0, f1, f2 = clip, clip[prev1], clip[prev2]
    out = np.empty((n, FLARE_DIM), dtype=np.float32)
    e = EMBED_DIM
    out[:, 0:e], out[:, e:2 * e], out[:, 2 * e:3 * e] = f2, f2 - f1, f1
    out[:, 3 * e:4 * e], out[:, 4 * e:] = f1 - f0, f0
    return out
