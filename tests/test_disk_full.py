"""A full disk at a write site of ``collect`` (one process and two workers) and of ``train``'s checkpoints: one line
naming the file and the free space, exit 1, nothing finished lost, and the command run again on a disk with room
gives what an uninterrupted run gives.

The full disk is injected (``GPAYN_ENOSPC_AT``, ``gpayn_data/faults.py``) at named write sites; one test fills a real
tmpfs instead (skipped where mounting one is not permitted). ``edit``, ``enrich`` and ``hub push`` are tested beside
their fixtures (``tests/gpayn_data/test_edit.py``, ``test_enrich.py``, ``test_hub.py``).
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from gpayn_data.collect import main as collect

from .faults import assert_disk_full, assert_same_dataset, assert_same_weights, run_cli

os.environ.setdefault("HF_HUB_OFFLINE", "1")
ARGS = ["--repo", "local/full", "--generator", "true_pose", "--object", "004_sugar_box", "--episodes", "3",
        "--checkpoint-every", "2", "--max-episode-steps", "10"]
PENDULUM = ["--env", "Pendulum-v1", "--method", "sac", "--obs", "state", "--steps", "300", "--eval-every", "100",
            "--eval-episodes", "1", "--hidden", "16,16", "--batch-size", "16", "--budget", "custom", "--learner",
            "thread"]
"""A training run of a few seconds with three checkpoints (steps 100, 200, 300)."""
AGAIN = "rerun the same command to resume"


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("full") / "reference"
    assert collect([*ARGS, "--root", str(root)]) == 0
    return root


def _left_over(folder: Path) -> list[str]:
    """Hidden spool, shard or temporary files anywhere below ``folder``."""
    return sorted(str(p.relative_to(folder)) for p in folder.rglob(".*"))


@pytest.mark.parametrize(("spec", "file"), [
    ("collection:1", "full/meta/gpayn_collection.json"),  # the collection record, before any episode
    ("spool:2", ".full.spool/.0000001.tmp"),  # the second episode's spool file
    ("finalize:1", "full/meta/episodes"),  # the first finalization: data footers written, episode metadata not
    ("episode:3", "full/data"),  # LeRobot writing the third episode, after the first finalization
])
def test_collect_on_a_full_disk_keeps_what_is_finished_and_the_same_command_resumes(
        spec: str, file: str, reference: Path, tmp_path: Path) -> None:
    root = tmp_path / "full"
    proc = run_cli("gpayn_data.collect", [*ARGS, "--root", str(root)], GPAYN_ENOSPC_AT=spec)
    assert_disk_full(proc, tmp_path / file, AGAIN)
    assert collect([*ARGS, "--root", str(root)]) == 0  # the same command, without --resume
    assert_same_dataset(root, reference)
    assert _left_over(tmp_path) == []  # no spool, no temporary file


def test_a_full_disk_in_one_collection_worker_is_reported_as_one(reference: Path, tmp_path: Path) -> None:
    root = tmp_path / "full"
    argv = [*ARGS, "--root", str(root), "--workers", "2"]
    proc = run_cli("gpayn_data.collect", argv, GPAYN_ENOSPC_AT="episode:1@shard-001")
    assert_disk_full(proc, tmp_path / ".full.shards/shard-001/data", AGAIN)
    assert collect(argv) == 0
    assert_same_dataset(root, reference)
    assert _left_over(tmp_path) == []


def test_a_full_disk_while_saving_a_checkpoint_keeps_the_last_one(tmp_path: Path) -> None:
    from gpayn_policies.train import main as train

    out = tmp_path / "run"
    proc = run_cli("gpayn_policies.train", [*PENDULUM, "--output", str(out)], GPAYN_ENOSPC_AT="checkpoint:2")
    assert_disk_full(proc, out / "checkpoints/.000000200.tmp", "rerun with --resume to continue from the last "
                     "checkpoint", only=False)  # train logs its set-up first
    assert sorted(p.name for p in (out / "checkpoints").iterdir()) == ["000000100", "last"]  # the temporary is gone
    assert os.readlink(out / "checkpoints/last") == "000000100"
    assert train([*PENDULUM, "--output", str(out), "--resume"]) == 0
    assert train([*PENDULUM, "--output", str(tmp_path / "straight")]) == 0
    assert os.readlink(out / "checkpoints/last") == "000000300"
    assert_same_weights(out, tmp_path / "straight")


@pytest.fixture
def small_disk(tmp_path: Path):
    """A real 8 MB tmpfs (needs root, or CAP_SYS_ADMIN: skipped elsewhere)."""
    mnt = tmp_path / "small"
    mnt.mkdir()
    if shutil.which("mount") is None:
        pytest.skip("no mount command here")
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=8m", "tmpfs", str(mnt)], capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.strip()}")
    yield mnt
    subprocess.run(["umount", "-l", str(mnt)], check=False)


def test_a_real_full_disk_during_a_collection(small_disk: Path, reference: Path) -> None:
    """The disk fills up wherever it does (room for about half the dataset): the same one line, and once space is
    freed the same command finishes the dataset an uninterrupted collection gives."""
    need = sum(p.stat().st_size for p in reference.rglob("*") if p.is_file())
    filler = small_disk / "filler"
    filler.write_bytes(b"\0" * (shutil.disk_usage(small_disk).free - need // 2))
    root = small_disk / "full"
    proc = run_cli("gpayn_data.collect", [*ARGS, "--root", str(root)])
    m = assert_disk_full(proc, small_disk, AGAIN)
    assert m["free"].endswith(" MB") and float(m["free"].split()[0]) < need / 1e6, m[0]
    filler.unlink()  # free space
    assert collect([*ARGS, "--root", str(root)]) == 0
    assert_same_dataset(root, reference)
    assert _left_over(small_disk) == []
