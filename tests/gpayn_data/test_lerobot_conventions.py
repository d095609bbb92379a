"""LeRobot conventions of a gpayn dataset: the robot state apart from the environment state, per-episode values in
``meta/episodes``, stock ``lerobot-train`` on a state-only dataset, and the migration of format-1 and -2 datasets."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from envs.observation import observation_spec
from gpayn_data import features as F
from gpayn_data.collect import main as collect
from gpayn_data.metadata import DatasetError, episodes
from gpayn_data.migrate import LEGACY_EPISODE_KEYS
from gpayn_policies.dataset_buffer import load_transitions
from gpayn_policies.errors import ReplayBufferError

os.environ.setdefault("HF_HUB_OFFLINE", "1")


@pytest.fixture(scope="module")
def small(tmp_path_factory) -> Path:
    """A state-only dataset: 2 episodes of 15 steps."""
    root = tmp_path_factory.mktemp("conv") / "small"
    assert collect(["--repo", "local/small", "--root", str(root), "--generator", "true_pose", "--object",
                    "004_sugar_box", "--episodes", "2", "--max-episode-steps", "15"]) == 0
    return root


def test_state_and_environment_state_are_apart_with_names(small: Path) -> None:
    feats = json.loads((small / "meta/info.json").read_text())["features"]
    assert feats[F.STATE]["names"] == F.STATE_NAMES and len(F.STATE_NAMES) == 32
    assert feats[F.ENV_STATE]["names"][:3] == ["object_center.x", "object_center.y", "object_center.z"]
    assert len(F.ENV_STATE_NAMES) == 13 and "object_height" in F.ENV_STATE_NAMES
    assert feats[F.NEXT_STATE]["names"] == F.STATE_NAMES
    assert feats[F.NEXT_ENV_STATE]["names"] == F.ENV_STATE_NAMES
    assert not any(k.startswith("episode.") for k in feats)  # per-episode values are not frame columns
    frames = pq.read_table(sorted((small / "data").glob("*/*.parquet"))).to_pandas()
    record = np.concatenate([np.stack(frames[F.STATE]), np.stack(frames[F.ENV_STATE])], axis=1)
    for mode, dim in (("state", 42), ("proprio", 23)):  # each mode's layout, picked from the record by name
        buf = load_transitions(small, mode=mode)
        names = observation_spec(mode).names
        assert buf.obs.shape[1] == dim == len(names)
        cols = [(F.STATE_NAMES + F.ENV_STATE_NAMES).index(n) for n in names]
        np.testing.assert_array_equal(buf.obs.numpy(), record[:, cols])


def test_per_episode_values_live_in_meta_episodes(small: Path) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    meta = LeRobotDatasetMetadata("local/small", root=small)
    assert meta.episodes["gpayn/seed"] == [0, 1] and meta.episodes["gpayn/object"] == ["004_sugar_box"] * 2
    table = episodes(root=small)
    assert list(table["seed"]) == [0, 1] and list(table["length"]) == list(meta.episodes["length"]) == [15, 15]
    assert list(table["cause"]) == ["timeout", "timeout"] and len(table["grasp_pose"][0]) == 7
    assert not (small / "meta/gpayn_episodes.parquet").exists()


def _train(small: Path, out: Path, policy: str, *extra: str) -> None:
    train = Path(sys.executable).parent / "lerobot-train"
    cmd = [str(train), f"--policy.type={policy}", "--dataset.repo_id=local/small", f"--dataset.root={small}",
           "--policy.device=cpu", "--policy.push_to_hub=false", *extra, "--steps=2", "--batch_size=2",
           "--num_workers=0", "--save_freq=2", "--eval_freq=0", "--wandb.enable=false", f"--output_dir={out}"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert proc.returncode == 0, proc.stderr[-3000:]
    config = json.loads((out / "checkpoints/000002/pretrained_model/config.json").read_text())
    assert {F.STATE, F.ENV_STATE} <= set(config["input_features"])


@pytest.mark.slow
def test_stock_lerobot_train_act_runs_on_a_state_only_dataset(small: Path, tmp_path: Path) -> None:
    _train(small, tmp_path / "act", "act", "--policy.pretrained_backbone_weights=null", "--policy.chunk_size=5",
           "--policy.n_action_steps=5")


@pytest.mark.slow
def test_stock_lerobot_train_diffusion_runs_on_a_state_only_dataset(small: Path, tmp_path: Path) -> None:
    _train(small, tmp_path / "diffusion", "diffusion", "--policy.horizon=8", "--policy.n_action_steps=4",
           "--policy.down_dims=[32,64]", "--policy.num_inference_steps=2")


def _format1_copy(small: Path, root: Path) -> pd.DataFrame:
    """``small`` rewritten as gpayn format 1 wrote it, through LeRobot's own writer: the object estimate inside a
    23-d ``observation.state``, 10 ``episode.*`` frame columns and ``meta/gpayn_episodes.parquet``."""
    table = episodes(root=small)
    frames = pq.read_table(sorted((small / "data").glob("*/*.parquet"))).to_pandas()
    feats = {k: v for k, v in F.dataset_features(images=False, clip=False).items()
             if k not in (F.ENV_STATE, F.NEXT_ENV_STATE)}
    for key in (F.STATE, F.NEXT_STATE):
        feats[key] = {"dtype": "float32", "shape": (23,), "names": F.LEGACY_STATE_NAMES + F.LEGACY_ENV_STATE_NAMES}
    vectors = {"success": ("bool", 1), "seed": ("int64", 1), "length": ("int64", 1), "return": ("float32", 1),
               "grasp_pose": ("float32", 7), "pregrasp_position": ("float32", 3), "object_init_pose": ("float32", 7)}
    for key in LEGACY_EPISODE_KEYS:
        name = key.removeprefix("episode.")
        dtype, size = vectors.get(name, ("string", 1))
        feats[key] = {"dtype": dtype, "shape": (size,), "names": None}
    ds = LeRobotDataset.create("local/old", fps=40, features=feats, root=root, use_videos=False)
    for k, row in table.iterrows():
        for _, f in frames[frames["episode_index"] == k].iterrows():
            frame = {key: np.asarray(f[key], dtype=feats[key]["dtype"]).reshape(feats[key]["shape"])
                     for key in (F.ACTION, F.REWARD, F.DONE, F.TRUNCATED, F.SUCCESS, F.OBJECT_Z)}
            frame[F.STATE] = np.concatenate([f[F.STATE][:20], f[F.ENV_STATE][:3]]).astype(np.float32)
            frame[F.NEXT_STATE] = np.concatenate([f[F.NEXT_STATE][:20], f[F.NEXT_ENV_STATE][:3]]).astype(np.float32)
            for key in LEGACY_EPISODE_KEYS:
                dtype, size = feats[key]["dtype"], feats[key]["shape"]
                value = row[key.removeprefix("episode.")]
                frame[key] = str(value) if dtype == "string" else np.asarray(value, dtype=dtype).reshape(size)
            ds.add_frame({**frame, "task": "grasp the 004_sugar_box"})
        ds.save_episode()
    ds.finalize()
    table.to_parquet(root / "meta/gpayn_episodes.parquet", index=False)
    collection = json.loads((small / "meta/gpayn_collection.json").read_text())
    (root / "meta/gpayn_collection.json").write_text(json.dumps({**collection, "format_version": 1}))
    return table


def _format2_copy(small: Path, root: Path) -> None:
    """``small`` as gpayn format 2 wrote it: the first 20 robot and 3 world elements of each state column."""
    table = episodes(root=small)
    frames = pq.read_table(sorted((small / "data").glob("*/*.parquet"))).to_pandas()
    feats = F.dataset_features(images=False, clip=False)
    legacy = {F.STATE: F.LEGACY_STATE_NAMES, F.NEXT_STATE: F.LEGACY_STATE_NAMES,
              F.ENV_STATE: F.LEGACY_ENV_STATE_NAMES, F.NEXT_ENV_STATE: F.LEGACY_ENV_STATE_NAMES}
    for key, names in legacy.items():
        feats[key] = {"dtype": "float32", "shape": (len(names),), "names": list(names)}
    ds = LeRobotDataset.create("local/old2", fps=40, features=feats, root=root, use_videos=False)
    for k in range(len(table)):
        for _, f in frames[frames["episode_index"] == k].iterrows():
            frame = {key: np.asarray(f[key], dtype=feats[key]["dtype"]).reshape(feats[key]["shape"])
                     for key in (F.ACTION, F.REWARD, F.DONE, F.TRUNCATED, F.SUCCESS, F.OBJECT_Z)}
            for key, names in legacy.items():
                frame[key] = np.asarray(f[key][: len(names)], dtype=np.float32)
            ds.add_frame({**frame, "task": "grasp the 004_sugar_box"})
        ds.save_episode()
    ds.finalize()
    from gpayn_data.metadata import EPISODE_PREFIX, episode_columns

    eps_file = sorted((root / "meta/episodes").glob("*/*.parquet"))[0]
    eps = pq.read_table(eps_file).to_pandas()
    extra = [episode_columns(r) for r in table.to_dict("records")]
    for key in extra[0]:
        eps[key] = [e[key] for e in extra]
    eps.to_parquet(eps_file, index=False)
    assert any(c.startswith(EPISODE_PREFIX) for c in eps.columns)
    collection = json.loads((small / "meta/gpayn_collection.json").read_text())
    (root / "meta/gpayn_collection.json").write_text(json.dumps({**collection, "format_version": 2}))


def _frames(root: Path) -> pd.DataFrame:
    return pq.read_table(sorted((root / "data").glob("*/*.parquet"))).to_pandas()


def _migrate(src: Path, out: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "gpayn_data.migrate", "local/old", "--root", str(src),
                           "--out-root", str(out)], capture_output=True, text=True, timeout=300)


def test_format1_dataset_is_refused_then_migrated_without_loss(small: Path, tmp_path: Path) -> None:
    old, new = tmp_path / "old", tmp_path / "new"
    table = _format1_copy(small, old)
    before = {p: p.read_bytes() for p in old.rglob("*") if p.is_file()}
    with pytest.raises(DatasetError, match="gpayn_data.migrate"):
        episodes(root=old)
    proc = subprocess.run([sys.executable, "-m", "gpayn_data.inspect", "local/old", "--root", str(old)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "python -m gpayn_data.migrate" in proc.stderr
    proc = _migrate(old, new)
    assert proc.returncode == 0, proc.stderr
    assert before == {p: p.read_bytes() for p in old.rglob("*") if p.is_file()}  # the source is untouched
    assert json.loads((new / "meta/info.json").read_text())["gpayn"]["format_version"] == 3
    ds = LeRobotDataset("local/old", root=new)
    assert ds.num_episodes == 2 and ds[3][F.ENV_STATE].shape == (13,)
    for mode in ("state", "proprio"):
        np.testing.assert_array_equal(load_transitions(new, mode=mode).obs.numpy(),
                                      load_transitions(small, mode=mode).obs.numpy())
    pd.testing.assert_frame_equal(episodes(root=new), table)
    proc = _migrate(new, tmp_path / "again")
    assert proc.returncode == 2 and "already gpayn format 3" in proc.stderr


def test_format2_dataset_gains_the_markov_state_by_exact_replay(small: Path, tmp_path: Path) -> None:
    """The replayed elements equal what collecting records today, bit for bit, and so do LeRobot's stats."""
    old, new = tmp_path / "old2", tmp_path / "new2"
    _format2_copy(small, old)
    with pytest.raises(ReplayBufferError, match="format-2 dataset.*gpayn_data.migrate"):
        load_transitions(old)
    proc = _migrate(old, new)
    assert proc.returncode == 0, proc.stderr
    a, b = _frames(small), _frames(new)
    for key in (F.STATE, F.ENV_STATE, F.NEXT_STATE, F.NEXT_ENV_STATE):
        np.testing.assert_array_equal(np.stack(b[key]), np.stack(a[key]))
    info = json.loads((new / "meta/info.json").read_text())
    assert info["features"][F.ENV_STATE]["names"] == F.ENV_STATE_NAMES
    stats_a = json.loads((small / "meta/stats.json").read_text())
    stats_b = json.loads((new / "meta/stats.json").read_text())
    for key in (F.STATE, F.ENV_STATE):
        for stat in ("min", "max", "mean", "std"):
            np.testing.assert_allclose(stats_b[key][stat], stats_a[key][stat], rtol=1e-5, atol=1e-7)
    ds = LeRobotDataset("local/old2", root=new)  # stock LeRobot reads the migrated copy
    assert ds[0][F.STATE].shape == (32,)
    collection = json.loads((new / "meta/gpayn_collection.json").read_text())
    assert collection["format_version"] == 3 and collection["migrations"][-1]["from"] == 2


def test_an_older_spool_is_refused_and_kept(tmp_path: Path) -> None:
    """Episodes spooled by an older gpayn (killed before its first finalization) lack the format-3 elements: the
    writer says so in one line and leaves the spool on disk, rather than write a dataset with holes."""
    from envs.demonstrator import ScriptedDemonstrator
    from envs.errors import GpaynError
    from gpayn_data.recorder import EpisodeRecord, make_env, record_episode
    from gpayn_data.spool import EpisodeSpool
    from gpayn_data.writer import EpisodeWriter

    env = make_env("004_sugar_box", "true_pose", images=False, clip=False, max_episode_steps=5)
    record = record_episode(env, ScriptedDemonstrator(), seed=3)
    env.close()
    legacy = [{**{k: v for k, v in f.items() if k not in (F.ENV_STATE, F.NEXT_ENV_STATE)},
               F.STATE: np.concatenate([f[F.STATE][:20], f[F.ENV_STATE][:3]]),
               F.NEXT_STATE: np.concatenate([f[F.NEXT_STATE][:20], f[F.NEXT_ENV_STATE][:3]]),
               **{k: str(record.row[k.removeprefix("episode.")]) for k in LEGACY_EPISODE_KEYS[:3]}}
              for f in record.frames]
    root = tmp_path / "ds"
    EpisodeSpool(root).put(0, EpisodeRecord(legacy, record.row))
    spooled = sorted(p for p in tmp_path.rglob("*") if p.is_file())
    with pytest.raises(GpaynError, match="recorded by an older gpayn .*migrate"):
        EpisodeWriter("local/ds", root, F.dataset_features(images=False, clip=False), create=True)
    assert set(spooled) <= set(p for p in tmp_path.rglob("*") if p.is_file())
