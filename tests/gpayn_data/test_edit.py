"""``gpayn_data.edit``: LeRobot's delete_episodes / split_dataset on a real gpayn dataset, with the per-episode
``gpayn/*`` columns written back re-indexed (LeRobot's tools alone drop them)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from gpayn_data import episodes
from gpayn_data import features as F
from gpayn_data.collect import main as collect
from gpayn_data.edit import main as edit
from gpayn_data.metadata import DatasetError

os.environ.setdefault("HF_HUB_OFFLINE", "1")


@pytest.fixture(scope="module")
def four(tmp_path_factory) -> Path:
    """4 state-only episodes of 6 steps, each with its own seed."""
    root = tmp_path_factory.mktemp("edit") / "four"
    assert collect(["--repo", "local/four", "--root", str(root), "--generator", "true_pose", "--episodes", "4",
                    "--max-episode-steps", "6"]) == 0
    return root


def _states(root: Path) -> list[np.ndarray]:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset("local/x", root=root, video_backend="pyav")  # stock LeRobot loads the result
    by_episode: dict[int, list] = {}
    for i in range(len(ds)):
        item = ds[i]
        by_episode.setdefault(int(item["episode_index"]), []).append(item[F.STATE].numpy())
    return [np.stack(by_episode[k]) for k in sorted(by_episode)]


def test_delete_keeps_the_per_episode_metadata_reindexed(four: Path, tmp_path: Path) -> None:
    from lerobot.datasets import dataset_tools
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    out = tmp_path / "three"
    assert edit(["local/four", "--root", str(four), "--delete", "1", "--out", str(out)]) == 0
    src, got = episodes(root=four), episodes(root=out)
    assert list(got["episode_index"]) == [0, 1, 2]
    assert list(got["seed"]) == list(src["seed"].iloc[[0, 2, 3]])
    assert got.drop(columns="episode_index").equals(src.iloc[[0, 2, 3]].drop(columns="episode_index")
                                                    .reset_index(drop=True))
    before, after = _states(four), _states(out)
    assert all(np.array_equal(a, b) for a, b in zip(after, [before[0], before[2], before[3]], strict=True))
    # what this fixes: the stock tool alone leaves a dataset whose episode metadata is gone
    dataset_tools.delete_episodes(LeRobotDataset("local/four", root=four, video_backend="pyav"), [1],
                                  output_dir=tmp_path / "stock", repo_id="local/stock")
    with pytest.raises(DatasetError, match="lacks the per-episode columns"):
        episodes(root=tmp_path / "stock")


def test_split_by_fraction_and_resume_refused(four: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "splits"
    assert edit(["local/four", "--root", str(four), "--split", "train=0.75,val=0.25", "--out", str(out)]) == 0
    src = episodes(root=four)
    assert list(episodes(root=out / "train")["seed"]) == list(src["seed"].iloc[:3])
    assert list(episodes(root=out / "val")["seed"]) == [src["seed"].iloc[3]]
    capsys.readouterr()
    code = collect(["--repo", "local/four", "--root", str(out / "train"), "--generator", "true_pose", "--episodes",
                    "5", "--max-episode-steps", "6", "--resume"])
    assert code == 2 and "made by gpayn_data.edit" in capsys.readouterr().err


@pytest.mark.parametrize(("args", "needle"), [
    (["--delete", "9"], "has episodes 0..3"),
    (["--delete", "0-3"], "leave no episodes"),
    (["--split", "train"], "bad --split"),
    (["--split", "train=0.0,val=1.0"], "at least one"),
])
def test_bad_edits_exit_2_with_one_line(args: list[str], needle: str, four: Path, tmp_path: Path, capsys) -> None:
    assert edit(["local/four", "--root", str(four), *args, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1 and not (tmp_path / "x").exists()


@pytest.mark.parametrize("args", [["--delete", "1"], ["--split", "train=0.75,val=0.25"]])
def test_a_full_disk_leaves_no_half_edit_and_the_same_command_redoes_it(args: list[str], four: Path,
                                                                       tmp_path: Path) -> None:
    """A full disk after LeRobot wrote the new dataset, before its per-episode columns are back (``edit:2``): one
    line, exit 1, nothing at ``--out`` and no temporary folder left; the same command then writes what an
    uninterrupted edit writes."""
    from gpayn_data.metadata import read_collection

    from ..faults import assert_disk_full, assert_same_dataset, run_cli

    argv = ["local/four", "--root", str(four), *args]
    assert edit([*argv, "--out", str(tmp_path / "straight")]) == 0
    out = tmp_path / "out"
    proc = run_cli("gpayn_data.edit", [*argv, "--out", str(out)], GPAYN_ENOSPC_AT="edit:2")
    assert_disk_full(proc, tmp_path / ".out.editing", "rerun the same command to resume", only=False)  # LeRobot logs
    assert sorted(p.name for p in tmp_path.iterdir()) == ["straight"]
    assert edit([*argv, "--out", str(out)]) == 0
    for name in ([""] if args[0] == "--delete" else ["train", "val"]):
        assert_same_dataset(out / name, tmp_path / "straight" / name)
        assert read_collection(out / name) == read_collection(tmp_path / "straight" / name)
