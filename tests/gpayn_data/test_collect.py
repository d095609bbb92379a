"""Collection with the real env, the real LeRobot classes and real files: round trip, resume, refusal, errors."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from gpayn_data import episodes
from gpayn_data import features as F
from gpayn_data.collect import main

os.environ.setdefault("HF_HUB_OFFLINE", "1")
BASE = ["--generator", "true_pose", "--object", "004_sugar_box"]


def _collect(root: Path, *extra: str, repo: str = "local/test") -> int:
    return main(["--repo", repo, "--root", str(root), *BASE, *extra])


def _frames(root: Path):
    files = sorted((root / "data").glob("chunk-*/file-*.parquet"))
    return pq.read_table(files).to_pandas()


def _tree_digest(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def three(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("ds") / "three"
    assert _collect(root, "--episodes", "3", "--checkpoint-every", "2") == 0
    return root


def test_stock_lerobot_loads_and_frames_equal_the_env(three: Path) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from envs import ICubGraspEnv
    from envs.demonstrator import ScriptedDemonstrator

    ds = LeRobotDataset("local/test", root=three, video_backend="pyav")
    table = episodes(root=three)
    assert ds.num_episodes == 3 == len(table)
    assert ds.num_frames == int(table["length"].sum())
    # Re-run episode 1 (seed 1) in a fresh env and compare frame by frame.
    env = ICubGraspEnv(object="004_sugar_box", grasp_generator="true_pose")
    obs, info = env.reset(seed=1)
    demo = ScriptedDemonstrator()
    demo.reset(env)
    start = int(ds.meta.episodes[1]["dataset_from_index"])
    t, done = 0, False
    while not done:
        action = demo.act(obs)
        item = ds[start + t]
        np.testing.assert_allclose(item[F.STATE].numpy(), F.state_vector(obs), atol=1e-6)
        np.testing.assert_allclose(item[F.ENV_STATE].numpy(), F.environment_state_vector(obs), atol=1e-6)
        np.testing.assert_allclose(item[F.ACTION].numpy(), action, atol=1e-7)
        obs, reward, term, trunc, step_info = env.step(action)
        assert item[F.REWARD].item() == pytest.approx(reward, abs=1e-5)
        assert bool(item[F.DONE]) == term and bool(item[F.TRUNCATED]) == trunc
        np.testing.assert_allclose(item[F.NEXT_STATE].numpy(), F.state_vector(obs), atol=1e-6)
        np.testing.assert_allclose(item[F.NEXT_ENV_STATE].numpy(), F.environment_state_vector(obs), atol=1e-6)
        assert item["task"] == "grasp the 004_sugar_box"
        t, done = t + 1, term or trunc
    row = table.iloc[1]
    assert row["length"] == t and bool(row["success"]) == step_info["is_success"] and row["seed"] == 1
    assert row["cause"] == step_info["cause"]
    np.testing.assert_allclose(row["object_init_pose"], info["object_init_pose"], atol=1e-6)
    np.testing.assert_allclose(row["grasp_pose"][:3], info["grasp_position"], atol=1e-6)
    coll = json.loads((three / "meta/gpayn_collection.json").read_text())
    assert coll["config"]["generator"] == "true_pose" and coll["runs"][-1]["status"] == "complete"
    assert json.loads((three / "meta/info.json").read_text())["gpayn"]["format_version"] == 3


def test_existing_dataset_is_refused_without_resume(three: Path, capsys) -> None:
    before = _tree_digest(three)
    assert _collect(three, "--episodes", "5") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--resume" in err[0]
    assert _tree_digest(three) == before


def test_resume_with_other_content_is_refused(three: Path, capsys) -> None:
    assert _collect(three, "--episodes", "5", "--resume", "--seed", "7") == 2
    assert "cannot resume" in capsys.readouterr().err


@pytest.mark.parametrize(("argv", "needle"), [
    (["--repo", "no_namespace"], "bad repo id"),
    (["--repo", "local/x", "--object", "banana"], "004_sugar_box"),
    (["--repo", "local/x", "--generator", "magic"], "superquadric"),
    (["--repo", "local/x", "--episodes", "0"], "--episodes"),
])
def test_bad_input_exits_2_with_one_line(argv: list[str], needle: str, tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "gpayn_data.collect", *argv, "--root", str(tmp_path / "x")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    lines = [ln for ln in proc.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0], proc.stderr
    assert not (tmp_path / "x").exists()


def _wait_for_episodes(root: Path, n: int, proc: subprocess.Popen, timeout: float = 240) -> None:
    deadline = time.time() + timeout
    while time.time() < deadline:
        try:  # finalized episodes: rows of the footer-complete meta/episodes files
            if sum(pq.ParquetFile(f).metadata.num_rows for f in (root / "meta/episodes").glob("*/*.parquet")) >= n:
                return
        except Exception:  # noqa: BLE001 - a file still being written
            pass
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        time.sleep(0.2)
    raise TimeoutError


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_killed_collection_resumes_and_matches_an_uninterrupted_one(sig: int, three: Path, tmp_path: Path) -> None:
    root = tmp_path / "killed"
    cmd = [sys.executable, "-m", "gpayn_data.collect", "--repo", "local/test", "--root", str(root), *BASE,
           "--episodes", "3", "--checkpoint-every", "1"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    _wait_for_episodes(root, 1, proc)
    time.sleep(0.3)  # now mid-way through a later episode
    proc.send_signal(sig)
    proc.wait(timeout=120)
    kept = len(episodes(root=root))
    assert kept >= 1
    if sig == signal.SIGTERM:
        assert proc.returncode == 130
    resumed = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset("local/test", root=root, video_backend="pyav")
    assert ds.num_episodes == 3
    a, b = _frames(root), _frames(three)
    for col in (F.STATE, F.ACTION, F.REWARD, "episode_index", "index"):
        np.testing.assert_array_equal(np.stack(a[col].to_numpy()), np.stack(b[col].to_numpy()))
    assert list(episodes(root=root)["seed"]) == [0, 1, 2]


def test_two_workers_give_the_same_dataset(three: Path, tmp_path: Path) -> None:
    root = tmp_path / "parallel"
    assert _collect(root, "--episodes", "3", "--workers", "2") == 0
    a, b = _frames(root), _frames(three)
    assert list(a.columns) == list(b.columns) and len(a) == len(b)
    for col in a.columns:
        np.testing.assert_array_equal(np.stack(a[col].to_numpy()), np.stack(b[col].to_numpy()), err_msg=col)
    pd_a, pd_b = episodes(root=root), episodes(root=three)
    assert list(pd_a["seed"]) == list(pd_b["seed"]) and list(pd_a["success"]) == list(pd_b["success"])
    assert not any(p.name.startswith(".") for p in root.parent.iterdir())  # shards merged and cleaned up


@pytest.mark.slow
def test_a_failing_worker_is_reported_with_its_own_error_and_exit_1(tmp_path: Path, capfd,
                                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """An ordinary error in one worker of ``--workers 2`` (not a kill, not Ctrl-C): its message, exit 1, and the
    shards stay for ``--resume``, which finishes the dataset (GPAYN_REDUCED=1 skips the resume: ~40 s less here;
    test_crash_safety resumes after a worker's death)."""
    root, short = tmp_path / "failing", ("--episodes", "2", "--workers", "2", "--max-episode-steps", "5")
    monkeypatch.setenv("GPAYN_FAIL_AT", "saved:1@shard-001")  # the spawned workers inherit it
    assert _collect(root, *short) == 1
    err = capfd.readouterr().err
    errors = [line for line in err.splitlines() if "error:" in line]
    assert len(errors) == 1 and "Traceback" not in err and "interrupted" not in err, err[-2000:]
    assert ("collection worker 1 (shard-001) failed: InjectedFault: injected fault at 'saved' (hit 1) in shard-001; "
            "its finished episodes are kept in") in errors[0], errors[0]
    assert (root.parent / f".{root.name}.shards" / "plan.json").is_file()
    if os.environ.get("GPAYN_REDUCED") == "1":
        return
    monkeypatch.delenv("GPAYN_FAIL_AT")
    assert _collect(root, *short, "--resume") == 0
    assert list(episodes(root=root)["seed"]) == [0, 1]


_HARD_STOP = """
import os, sys
from pathlib import Path
from envs.demonstrator import ScriptedDemonstrator
from gpayn_data import features as F
from gpayn_data.recorder import make_env, record_episode
from gpayn_data.writer import EpisodeWriter
root = Path(sys.argv[1])
writer = EpisodeWriter("local/test", root, F.dataset_features(images=False, clip=False), create=True,
                       checkpoint_every=2)
env = make_env("004_sugar_box", "true_pose", images=False, clip=False)
for seed in range(3):
    writer.add(record_episode(env, ScriptedDemonstrator(), seed))
os._exit(0)  # as a hard kill: episode 2 is written but never finalized
"""


def test_repair_drops_only_the_unfinalized_segment(tmp_path: Path) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from gpayn_data.spool import repair_dataset

    root = tmp_path / "hard"
    subprocess.run([sys.executable, "-c", _HARD_STOP, str(root)], check=True, timeout=300)
    with pytest.raises(Exception):  # noqa: B017 - LeRobot cannot read the footer-less tail
        LeRobotDataset("local/test", root=root).hf_dataset[:]
    assert repair_dataset(root) == 2
    ds = LeRobotDataset("local/test", root=root)
    assert ds.num_episodes == 2 and len(ds) == ds.num_frames == len(ds.hf_dataset)
    assert json.loads((root / "meta/stats.json").read_text())[F.STATE]["count"][0] == ds.num_frames


def test_superquadric_episodes_depend_only_on_their_seed() -> None:
    """An env's k-th reset must not depend on the episodes it ran before (workers and resumes rely on it)."""
    from envs import ICubGraspEnv

    a, b = ICubGraspEnv(grasp_generator="superquadric"), ICubGraspEnv(grasp_generator="superquadric")
    a.reset(seed=5)
    _, info_a = a.reset(seed=7)
    _, info_b = b.reset(seed=7)
    np.testing.assert_array_equal(info_a["grasp_position"], info_b["grasp_position"])
    np.testing.assert_array_equal(info_a["object_center"], info_b["object_center"])
