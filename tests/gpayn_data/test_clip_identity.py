"""One CLIP per dataset, known and checked: the offline fallback is the same network in every process, datasets and
checkpoints record which CLIP made their features, and nothing mixes features of two CLIPs."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from gpayn_data import features as F

OFFLINE = {**os.environ, "HF_HUB_OFFLINE": "1"}
OFFLINE.pop("GPAYN_CLIP_WEIGHTS", None)
STEPS = ["--generator", "true_pose", "--object", "004_sugar_box", "--episodes", "1", "--max-episode-steps", "6"]


def _run(module: str, *args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True, timeout=600,
                          env=env or OFFLINE)


def _clip(root: Path) -> np.ndarray:
    table = pq.read_table(sorted((root / "data").glob("*/*.parquet")), columns=[F.CLIP])
    return np.stack(table.column(F.CLIP).to_numpy(zero_copy_only=False))


@pytest.fixture(scope="module")
def clip_ds(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("clipid") / "vision"
    proc = _run("gpayn_data.collect", "--repo", "local/vision", "--root", str(root), "--clip", *STEPS)
    assert proc.returncode == 0, proc.stderr
    return root


def test_enrich_clip_equals_collect_clip_across_processes(clip_ds: Path, tmp_path: Path) -> None:
    state, enriched = tmp_path / "state", tmp_path / "enriched"
    assert _run("gpayn_data.collect", "--repo", "local/state", "--root", str(state), *STEPS).returncode == 0
    proc = _run("gpayn_data.enrich", "local/state", "--root", str(state), "--clip", "--out-repo", "local/enriched",
                "--out-root", str(enriched))
    assert proc.returncode == 0, proc.stderr
    # two processes, one network: equal up to float32 rounding (enrich encodes in batches, collect one image per
    # step, so the matmuls block differently: ~2e-6 here; an unseeded fallback differed by ~5)
    np.testing.assert_allclose(_clip(enriched), _clip(clip_ds), rtol=0, atol=1e-4)
    for root in (clip_ds, enriched):
        assert json.loads((root / "meta/gpayn_collection.json").read_text())["clip"] == "random-init:seed=0"


def test_another_clip_is_refused_on_resume_and_in_training(clip_ds: Path, tmp_path: Path) -> None:
    weights = tmp_path / "other_clip.pt"
    weights.write_bytes(b"not the fallback network")
    other = {**OFFLINE, "GPAYN_CLIP_WEIGHTS": str(weights)}
    before = {p: p.read_bytes() for p in clip_ds.rglob("*") if p.is_file()}
    proc = _run("gpayn_data.collect", "--repo", "local/vision", "--root", str(clip_ds), "--clip", "--resume",
                *STEPS[:-4], "--episodes", "2", "--max-episode-steps", "6", env=other)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "random-init:seed=0" in proc.stderr and "cannot be mixed" in proc.stderr
    assert before == {p: p.read_bytes() for p in clip_ds.rglob("*") if p.is_file()}  # nothing was touched
    from gpayn_policies.dataset_buffer import check_dataset
    from gpayn_policies.errors import ReplayBufferError

    os.environ["GPAYN_CLIP_WEIGHTS"] = str(weights)
    try:
        with pytest.raises(ReplayBufferError, match="CLIP features were made by random-init:seed=0"):
            check_dataset(clip_ds, "vision")
    finally:
        del os.environ["GPAYN_CLIP_WEIGHTS"]
    check_dataset(clip_ds, "vision")  # the same CLIP: accepted


def test_a_vision_checkpoint_records_and_checks_its_clip(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from gpayn_policies.agent import SACAgent
    from gpayn_policies.checkpoint import CheckpointError, check_clip, from_pretrained, save_pretrained
    from gpayn_policies.config import SACConfig

    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.delenv("GPAYN_CLIP_WEIGHTS", raising=False)
    agent = SACAgent(8, 15, SACConfig(hidden_sizes=(8, 8)), seed=0)
    path = save_pretrained(agent, tmp_path / "ckpt", obs_mode="vision", obs_names=[f"o{i}" for i in range(8)])
    _, config = from_pretrained(path)
    assert config["clip"] == "random-init:seed=0"
    check_clip(config, path)
    weights = tmp_path / "w.pt"
    weights.write_bytes(b"x")
    monkeypatch.setenv("GPAYN_CLIP_WEIGHTS", str(weights))
    with pytest.raises(CheckpointError, match="trained on features of CLIP random-init:seed=0"):
        check_clip(config, path)
