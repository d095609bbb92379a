"""A hard kill at any moment of a training run: ``--resume`` ends with the weights an uninterrupted run ends with.

The run and its learner and env processes (the process group: a power cut) are SIGKILLed at a seeded-random moment
after the training loop started: while acting, updating, evaluating or writing a checkpoint. ``--resume`` continues
from ``checkpoints/last`` (or from the start, when no checkpoint was finished) and must give identical tensors.
Collection and enrich are killed the same way in ``tests/gpayn_data/test_crash_safety.py`` and ``test_enrich.py``.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import pytest

from .faults import assert_same_weights, kill_somewhere, run_and_kill

os.environ.setdefault("HF_HUB_OFFLINE", "1")
REDUCED = os.environ.get("GPAYN_REDUCED") == "1"
SLOW_FULL = [pytest.mark.slow, pytest.mark.skipif(REDUCED, reason="GPAYN_REDUCED=1 (CI) kills at one random moment")]
PENDULUM = ["--env", "Pendulum-v1", "--method", "sac", "--obs", "state", "--steps", "600", "--eval-every", "100",
            "--eval-episodes", "1", "--hidden", "16,16", "--batch-size", "16", "--budget", "custom"]
"""Six checkpoints in a few seconds; the default learner process (and its start-up) is part of what is killed."""
SECONDS: dict[str, float] = {}


def _argv(out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "gpayn_policies.train", *PENDULUM, "--output", str(out), *extra]


@pytest.fixture(scope="module")
def straight(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("train") / "straight"
    code, _, SECONDS["train"] = run_and_kill(_argv(out), None, marker="sac:")
    assert code == 0
    return out


@pytest.mark.parametrize("seed", [0, pytest.param(1, marks=SLOW_FULL), pytest.param(2, marks=SLOW_FULL)])
def test_a_kill_at_a_random_moment_of_training_resumes_to_the_same_weights(seed: int, straight: Path,
                                                                           tmp_path: Path) -> None:
    out = tmp_path / "killed"
    kill_somewhere(_argv(out), seed, SECONDS["train"], "sac:", lambda: shutil.rmtree(out, ignore_errors=True))
    code, killed, _ = run_and_kill(_argv(out, "--resume"), None, marker="sac:")  # as the others ran: same threads
    assert code == 0 and not killed
    assert os.readlink(out / "checkpoints/last") == "000000600"
    assert_same_weights(out, straight)
    assert not list((out / "checkpoints").glob(".*"))  # no temporary checkpoint left
