"""Small fixtures for the RL core: a tiny config and random batches with known shapes."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from gpayn_policies.buffer import Batch
from gpayn_policies.config import SACConfig

OBS_DIM, ACTION_DIM = 7, 3


def make_batch(n: int, seed: int = 0, obs_dim: int = OBS_DIM, action_dim: int = ACTION_DIM) -> Batch:
    g = torch.Generator().manual_seed(seed)
    return Batch(
        obs=torch.randn(n, obs_dim, generator=g),
        action=torch.rand(n, action_dim, generator=g) * 2 - 1,
        reward=torch.randn(n, generator=g),
        next_obs=torch.randn(n, obs_dim, generator=g),
        terminated=torch.rand(n, generator=g) < 0.2,
        truncated=torch.rand(n, generator=g) < 0.2,
        is_demo=torch.zeros(n, dtype=torch.bool),
    )


@pytest.fixture(autouse=True)
def one_torch_thread():
    """Tiny networks gain nothing from intra-op threads, and on a busy 2-core box they lose a lot."""
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


@pytest.fixture
def tiny_cfg() -> SACConfig:
    return SACConfig(hidden_sizes=(32, 32), batch_size=16, buffer_size=1000, target_entropy=None)


TINY = ["--obs", "state", "--hidden", "32,32", "--batch-size", "32", "--budget", "cpu", "--eval-episodes", "1",
        "--max-episode-steps", "150", "--generator", "true_pose"]
"""Train-CLI options of a tiny grasping run (true object pose, 2 x 32 nets, short episodes)."""


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    """Two scripted demos of the sugar box (true pose), once per test module."""
    from gpayn_data.collect import main as collect

    root = tmp_path_factory.mktemp("demos") / "sugar"
    assert collect(["--repo", "local/sugar", "--root", str(root), "--generator", "true_pose", "--episodes", "2"]) == 0
    return root
