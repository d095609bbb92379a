"""Demonstrations -> the replay buffer's tensors: the policies' side of the dataset contract.

What a dataset holds, how it is checked and how its policy observations are rebuilt is ``gpayn_data.transitions``
(the only place that opens a dataset's files); here its numpy ``Transitions`` become one ``Batch`` on the training
device, copied once into the preallocated tensors of our ``ReplayBuffer``. LeRobot's
``ReplayBuffer.from_lerobot_dataset`` builds transitions one ``dataset[i]`` at a time in Python (and loses the
truncated flag); ``benchmarks/buffer_load.py`` compares both.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from envs.observation import ObsMode
from gpayn_data import transitions
from gpayn_data.metadata import DatasetError
from gpayn_policies.buffer import Batch, ReplayBuffer
from gpayn_policies.errors import ReplayBufferError


def check_dataset(root: Path, mode: ObsMode) -> dict:
    """``transitions.check_dataset`` (every mismatch between the dataset and a ``mode`` policy at once), raised as
    ``ReplayBufferError``; returns the dataset's LeRobot info dict."""
    try:
        return transitions.check_dataset(root, mode)
    except DatasetError as e:
        raise ReplayBufferError(str(e)) from None


def load_transitions(root: str | Path | None = None, *, repo_id: str | None = None, mode: ObsMode = "state",
                     device: str | torch.device = "cpu") -> Batch:
    """All transitions of a checked dataset (``transitions.load_transitions``) as one ``Batch`` on ``device``
    (is_demo = True); a dataset that fails its checks raises ``ReplayBufferError``."""
    try:
        rows = transitions.load_transitions(root, repo_id=repo_id, mode=mode)
    except DatasetError as e:
        raise ReplayBufferError(str(e)) from None
    dev = torch.device(device)

    def t(a: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(a).to(dev)

    return Batch(t(rows.obs), t(rows.action), t(rows.reward), t(rows.next_obs), t(rows.terminated),
                 t(rows.truncated), torch.ones(len(rows), dtype=torch.bool, device=dev))


def fill_buffer(buffer: ReplayBuffer, demos: Batch) -> None:
    """Copy demo transitions into a buffer in one column-wise write."""
    buffer.add_batch(demos.obs, demos.action, demos.reward, demos.next_obs, demos.terminated, demos.truncated,
                     is_demo=True)
