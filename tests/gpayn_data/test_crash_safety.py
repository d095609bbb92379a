"""A hard kill at any moment of a collection loses at most the episode in flight, and ``--resume`` always continues.

Each case SIGKILLs a real ``collect`` process (or one of its workers) at a named point (``gpayn_data/faults.py``), or
the whole process group (the collection and its workers: a power cut) at a seeded-random moment, resumes with the
same command and compares the result with an uninterrupted collection, frame for frame.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from gpayn_data import episodes
from gpayn_data import features as F

from ..faults import assert_same_dataset, kill_somewhere, run_and_kill

os.environ.setdefault("HF_HUB_OFFLINE", "1")
ARGS = ["--repo", "local/crash", "--generator", "true_pose", "--object", "004_sugar_box", "--episodes", "5",
        "--checkpoint-every", "2", "--max-episode-steps", "80"]


def _collect(root: Path, *extra: str, kill_at: str | None = None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "GPAYN_KILL_AT"}
    if kill_at:
        env["GPAYN_KILL_AT"] = kill_at
    return subprocess.run([sys.executable, "-m", "gpayn_data.collect", *ARGS, "--root", str(root), *extra],
                          env=env, capture_output=True, text=True, timeout=600)


def _frames(root: Path):
    return pq.read_table(sorted((root / "data").glob("chunk-*/file-*.parquet"))).to_pandas()


SECONDS: dict[str, float] = {}
"""How long the uninterrupted collection ran after its progress bar appeared (the span the random kills fall in)."""


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("crash") / "reference"
    code, _, SECONDS["collect"] = run_and_kill(_argv(root), None, marker="collect:")
    assert code == 0
    return root


def _argv(root: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "gpayn_data.collect", *ARGS, "--root", str(root), *extra]


REDUCED = os.environ.get("GPAYN_REDUCED") == "1"
FULL_ONLY = pytest.mark.skipif(REDUCED, reason="GPAYN_REDUCED=1 (CI) runs 3 of the 5 kill points")
SLOW_FULL = [pytest.mark.slow, pytest.mark.skipif(REDUCED, reason="GPAYN_REDUCED=1 (CI) kills at one random moment")]


@pytest.mark.parametrize(("kill_at", "workers"), [
    ("spooled:1", 1),   # the first episode is only in the spool: nothing in the dataset yet
    pytest.param("saved:1", 1, marks=FULL_ONLY),  # LeRobot wrote it, before any finalization
    ("finalize:1", 1),  # during the first finalization: data footers written, episode metadata not
    pytest.param("saved:4", 1, marks=FULL_ONLY),  # after a finalization, in the middle of the next segment
    ("saved:2@shard-001", 2),  # one worker of a --workers 2 run
])
def test_resume_after_a_hard_kill_equals_an_uninterrupted_run(kill_at: str, workers: int, reference: Path,
                                                               tmp_path: Path) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root = tmp_path / "killed"
    killed = _collect(root, "--workers", str(workers), kill_at=kill_at)
    if workers == 1:
        assert killed.returncode == -9, killed.stderr[-2000:]
    else:  # the worker's death is reported with its own error, exit 1
        assert killed.returncode == 1, killed.stderr[-2000:]
        assert "collection worker 1 (shard-001) was killed by signal 9" in killed.stderr
        assert "Traceback" not in killed.stderr
    resumed = _collect(root, "--workers", str(workers), "--resume")
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    ds = LeRobotDataset("local/crash", root=root, video_backend="pyav")
    assert ds.num_episodes == 5 and len(ds.hf_dataset) == ds.num_frames
    a, b = _frames(root), _frames(reference)
    assert len(a) == len(b)
    for col in (F.STATE, F.ACTION, F.REWARD, "episode_index", "frame_index", "index", F.ENV_STATE):
        np.testing.assert_array_equal(np.stack(a[col].to_numpy()), np.stack(b[col].to_numpy()), err_msg=col)
    assert list(episodes(root=root)["seed"]) == list(range(5))
    assert not any(p.name.startswith(".") for p in root.parent.iterdir())  # spool and shards cleaned up


@pytest.mark.parametrize("workers", [1, 2])
@pytest.mark.parametrize("seed", [0, pytest.param(1, marks=SLOW_FULL), pytest.param(2, marks=SLOW_FULL)])
def test_a_kill_at_a_random_moment_resumes_to_an_uninterrupted_run(seed: int, workers: int, reference: Path,
                                                                   tmp_path: Path) -> None:
    """SIGKILL the collection and its workers (the process group) at a seeded-random moment after its progress bar
    appeared (wherever that lands: an env step, a spool write, LeRobot's writes, a finalization, the merge), then
    ``--resume``: the same dataset as an uninterrupted collection, and no spool or shard left. Seed 0 runs by
    default; 1 and 2 are ``slow`` and full-size only (``GPAYN_FULL=1``)."""
    root = tmp_path / "killed"

    def reset() -> None:  # a run the kill missed finished: start again from nothing
        for p in [root, *tmp_path.glob(".killed.*")]:
            shutil.rmtree(p, ignore_errors=True)

    kill_somewhere(_argv(root, "--workers", str(workers)), seed + 100 * workers, SECONDS["collect"], "collect:",
                   reset)
    resumed = _collect(root, "--workers", str(workers), "--resume")
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert_same_dataset(root, reference)
    assert not any(p.name.startswith(".") for p in tmp_path.iterdir())
