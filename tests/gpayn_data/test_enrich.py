"""``enrich`` adds head video and CLIP to a state-only dataset by replay, and the result is what ``collect --images
--clip`` records directly: same columns, same frames, same features, the source untouched, resumable after a kill.

One CLIP weights file (a seeded random init of the real architecture, no network) is shared by every run here, so
collection and enrich encode with the same tower.
"""

from __future__ import annotations

import hashlib
import json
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
from gpayn_data.collect import main as collect
from gpayn_data.enrich import main as enrich

os.environ.setdefault("HF_HUB_OFFLINE", "1")
STEPS = "10"
BASE = ["--generator", "true_pose", "--object", "004_sugar_box", "--episodes", "2", "--max-episode-steps", STEPS]


def _frames(root: Path):
    return pq.read_table(sorted((root / "data").glob("chunk-*/file-*.parquet"))).to_pandas()


def _digest(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def _column(df, col: str) -> np.ndarray:
    values = df[col].to_numpy()
    return np.stack(values) if values.dtype == object and not isinstance(values[0], str) else values


@pytest.fixture(scope="module")
def clip_weights(tmp_path_factory):
    import open_clip
    import torch

    from envs.perception.clip_flare import ARCH

    path = tmp_path_factory.mktemp("clip") / "clip_random_seed0.pt"
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(0)
        model = open_clip.create_model(ARCH, pretrained=None)
    torch.save({k: v.half() for k, v in model.state_dict().items()}, path)  # fp16: half the file, same for all runs
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("GPAYN_CLIP_WEIGHTS", str(path))
        yield path


@pytest.fixture(scope="module")
def source(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("enrich") / "state"
    assert collect(["--repo", "local/state", "--root", str(root), *BASE]) == 0
    return root


@pytest.fixture(scope="module")
def direct(source: Path, clip_weights: Path) -> Path:
    root = source.parent / "direct"
    assert collect(["--repo", "local/direct", "--root", str(root), *BASE, "--images", "--clip"]) == 0
    return root


@pytest.fixture(scope="module")
def enriched(source: Path, clip_weights: Path) -> tuple[Path, dict[str, str]]:
    before = _digest(source)
    out = source.parent / "enriched"
    assert enrich(["local/state", "--root", str(source), "--images", "--clip", "--out-repo", "local/enriched",
                   "--out-root", str(out), "--batch-size", "8", "--push", "local/enriched",
                   "--hub", str(source.parent / "hub")]) == 0
    return out, before


def test_the_finished_enrich_is_pushed_as_a_hub_revision(enriched) -> None:
    from gpayn_data import hub

    out, _ = enriched
    [rev] = hub.list_revisions("local/enriched", hub=out.parent / "hub")
    assert rev.name == "v1" and "with images+clip" in rev.message
    assert rev.files == sum(1 for p in out.rglob("*") if p.is_file() and p.relative_to(out).parts[0] != "images")


def test_enriched_dataset_equals_collecting_with_images_and_clip(enriched, direct: Path) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    out, _ = enriched
    a, b = _frames(out), _frames(direct)
    assert list(a.columns) == list(b.columns) and len(a) == len(b) == 2 * int(STEPS)
    for col in a.columns:
        if col != F.CLIP:
            np.testing.assert_array_equal(_column(a, col), _column(b, col), err_msg=col)
    # batches of 8 vs one image per forward: the same numbers up to float32 summation order
    np.testing.assert_allclose(_column(a, F.CLIP), _column(b, F.CLIP), rtol=0, atol=2e-5)
    info_a, info_b = (json.loads((r / "meta/info.json").read_text()) for r in (out, direct))
    assert info_a["features"] == info_b["features"] and info_a["gpayn"]["config"] == info_b["gpayn"]["config"]
    ea, eb = episodes(root=out), episodes(root=direct)
    for col in ea.columns.drop("grasp_time_s"):  # the generator's timing is the source's, not a content column
        np.testing.assert_array_equal(_column(ea, col), _column(eb, col), err_msg=col)
    ds, ref = (LeRobotDataset(r.name, root=r, video_backend="pyav") for r in (out, direct))
    assert ds.num_episodes == 2 and ds.meta.video_keys == [F.IMAGE]
    for i in (0, int(STEPS) - 1, int(STEPS), len(ds) - 1):  # both episodes' ends, decoded by stock LeRobot
        item = ds[i]
        assert item[F.IMAGE].shape == (3, 480, 640) and item[F.CLIP].shape == (512,)
        assert np.array_equal(item[F.IMAGE].numpy(), ref[i][F.IMAGE].numpy()), i
    assert not np.array_equal(ds[0][F.IMAGE].numpy(), ds[int(STEPS) - 1][F.IMAGE].numpy())  # the arm moved


def test_the_source_is_untouched_and_the_run_is_recorded(enriched, source: Path, clip_weights: Path) -> None:
    out, before = enriched
    assert _digest(source) == before
    run = json.loads((out / "meta/gpayn_collection.json").read_text())["runs"][-1]
    assert run["status"] == "complete"
    assert run["enrich"]["clip_weights"].startswith(f"file:{clip_weights.resolve()}#sha256=")
    assert run["enrich"]["source"]["root"] == str(source.resolve())
    assert not any(p.name.startswith(".") for p in out.parent.iterdir())  # no spool or frame files left


def test_resume_after_a_hard_kill_renders_only_what_is_missing(source: Path, direct: Path, clip_weights: Path,
                                                               tmp_path: Path, capsys) -> None:
    out = tmp_path / "killed"
    args = ["local/state", "--root", str(source), "--clip", "--out-repo", "local/killed", "--out-root", str(out),
            "--batch-size", "1"]
    env = {**os.environ, "GPAYN_KILL_AT": "saved:1", "OMP_NUM_THREADS": "1"}  # episode 0 written, not finalized
    killed = subprocess.run([sys.executable, "-m", "gpayn_data.enrich", *args], env=env, capture_output=True,
                            text=True, timeout=600)
    assert killed.returncode == -9, killed.stderr[-2000:]
    assert enrich(args) == 2  # an existing output is never taken over without --resume
    assert "pass --resume" in capsys.readouterr().err
    assert enrich([*args, "--resume"]) == 0
    printed = capsys.readouterr().out
    assert "1 episodes kept (1 from the spool)" in printed and f"this run: {STEPS} frames" in printed
    a, b = _frames(out), _frames(direct)
    for col in a.columns:  # one image per forward, as the collection: bit for bit
        if col != F.CLIP:
            np.testing.assert_array_equal(_column(a, col), _column(b, col), err_msg=col)
    # the killed run encoded episode 0 on one thread, this process on its own count: float32 summation order only
    np.testing.assert_allclose(_column(a, F.CLIP), _column(b, F.CLIP), rtol=0, atol=2e-5)
    assert enrich([*args, "--resume"]) == 0  # complete: nothing to do
    assert "nothing to do" in capsys.readouterr().out


def test_bad_input_exits_2_with_one_line(source: Path, direct: Path, tmp_path: Path, capsys) -> None:
    out = ["--out-repo", "local/x", "--out-root", str(tmp_path / "x")]
    cases = [
        (["local/state", "--root", str(source), *out], "pass --images and/or --clip"),
        (["local/none", "--root", str(tmp_path / "none"), "--clip", *out], "no dataset at"),
        (["local/state", "--root", str(source), "--clip", "--out-repo", "local/s", "--out-root", str(source)],
         "never modifies a dataset in place"),
        (["local/direct", "--root", str(direct), "--clip", *out], "already stores images"),
        (["local/state", "--root", str(source), "--clip", "--batch-size", "0", *out], "--batch-size must be >= 1"),
        (["local/state", "--root", str(source), "--clip", "--out-repo", "bad id"], "bad --out-repo repo id"),
    ]
    for argv, message in cases:
        assert enrich(argv) == 2, argv
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "x").exists()


@pytest.mark.slow
def test_stock_lerobot_train_act_runs_on_the_enriched_dataset(enriched, tmp_path: Path) -> None:
    out, _ = enriched
    train = Path(sys.executable).parent / "lerobot-train"
    cmd = [str(train), "--policy.type=act", "--dataset.repo_id=local/enriched", f"--dataset.root={out}",
           "--dataset.video_backend=pyav", "--policy.device=cpu", "--policy.push_to_hub=false",
           "--policy.pretrained_backbone_weights=null", "--policy.chunk_size=5", "--policy.n_action_steps=5",
           "--steps=2", "--batch_size=2", "--num_workers=0", "--save_freq=2", "--eval_freq=0",
           "--wandb.enable=false", f"--output_dir={tmp_path / 'act'}"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert proc.returncode == 0, proc.stderr[-3000:]
    model = tmp_path / "act/checkpoints/000002/pretrained_model"
    assert (model / "model.safetensors").is_file()
    assert F.IMAGE in json.loads((model / "config.json").read_text())["input_features"]



CLIP_ONLY = ["local/state", "--clip", "--batch-size", "1", "--checkpoint-every", "1"]
SECONDS: dict[str, float] = {}
"""How long the uninterrupted ``clip_only`` enrich ran after its progress bar appeared."""
SLOW_FULL = [pytest.mark.slow, pytest.mark.skipif(os.environ.get("GPAYN_REDUCED") == "1",
                                                  reason="GPAYN_REDUCED=1 (CI) kills at one random moment")]


def _clip_only(source: Path, out: Path) -> list[str]:
    return [*CLIP_ONLY, "--root", str(source), "--out-repo", f"local/{out.name}", "--out-root", str(out)]


@pytest.fixture(scope="module")
def clip_only(source: Path, clip_weights: Path) -> Path:
    """An uninterrupted ``enrich --clip`` of the source (a subprocess, as the faulted runs), timed."""
    from ..faults import run_and_kill

    out = source.parent / "clip_only"
    code, _, SECONDS["enrich"] = run_and_kill([sys.executable, "-m", "gpayn_data.enrich", *_clip_only(source, out)],
                                              None, marker="enrich:")
    assert code == 0
    return out


def test_a_full_disk_keeps_the_finished_episodes_and_resume_finishes(source: Path, clip_only: Path,
                                                                     tmp_path: Path) -> None:
    """A full disk while LeRobot writes the second episode (``episode:2``): one line, exit 1, the first episode
    finalized; ``--resume`` on a disk with room gives what an uninterrupted enrich gives (CLIP to float32 rounding:
    another thread count)."""
    from ..faults import assert_disk_full, assert_same_dataset, run_cli

    out = tmp_path / "clip_only"
    proc = run_cli("gpayn_data.enrich", _clip_only(source, out), GPAYN_ENOSPC_AT="episode:2")
    assert_disk_full(proc, out / "data", "rerun it with --resume to continue", only=False)  # (CLIP may warn first)
    assert len(episodes(root=out)) == 1
    assert enrich([*_clip_only(source, out), "--resume"]) == 0
    assert_same_dataset(out, clip_only, close=(F.CLIP,))
    assert not any(p.name.startswith(".") for p in tmp_path.iterdir())


@pytest.mark.parametrize("seed", [0, pytest.param(1, marks=SLOW_FULL), pytest.param(2, marks=SLOW_FULL)])
def test_a_kill_at_a_random_moment_resumes_to_an_uninterrupted_enrich(seed: int, source: Path, clip_only: Path,
                                                                      tmp_path: Path) -> None:
    """SIGKILL the enrich (its process group) at a seeded-random moment after its progress bar appeared, then
    ``--resume``: what an uninterrupted enrich writes. Seed 0 runs by default; 1 and 2 are ``slow``, full size only."""
    from ..faults import assert_same_dataset, kill_somewhere

    out = tmp_path / "clip_only"

    def reset() -> None:
        for p in [out, *tmp_path.glob(".clip_only.*")]:
            shutil.rmtree(p, ignore_errors=True)

    kill_somewhere([sys.executable, "-m", "gpayn_data.enrich", *_clip_only(source, out)], seed, SECONDS["enrich"],
                   "enrich:", reset)
    assert enrich([*_clip_only(source, out), "--resume"]) == 0
    assert_same_dataset(out, clip_only, close=(F.CLIP,))
    assert not any(p.name.startswith(".") for p in tmp_path.iterdir())
