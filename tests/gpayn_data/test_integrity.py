"""One integrity check for every reader (``gpayn_data/integrity.py``): a damaged dataset gets one line naming the file
and what is wrong, exit 2, and no network request; ``inspect --verify`` lists it; ``collect --resume`` refuses without
``--repair`` (saying what it would drop) and with it keeps the intact episodes and resumes to the dataset an
uninterrupted collection gives.

The dataset: 2 tiny episodes, one finalization each (``--checkpoint-every 1``), so episode 0 and episode 1 live in
their own data and ``meta/episodes`` files and each damage below hits episode 1 only.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import socket
import struct
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from gpayn_data import episodes
from gpayn_data.collect import main as collect_main
from gpayn_data.integrity import DatasetIntegrityError, mp4_problem, require_intact, verify

os.environ.setdefault("HF_HUB_OFFLINE", "1")
REPO = "local/integrity"
COLLECT = ["--repo", REPO, "--generator", "true_pose", "--object", "004_sugar_box", "--max-episode-steps", "10",
           "--episodes", "2", "--checkpoint-every", "1"]
DATA_1, META_1 = "data/chunk-000/file-001.parquet", "meta/episodes/chunk-000/file-001.parquet"


def _cut_in_half(root: Path) -> None:
    f = root / DATA_1
    f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])


def _truncate_meta(root: Path) -> None:
    f = root / META_1
    f.write_bytes(f.read_bytes()[: f.stat().st_size * 2 // 3])


def _frames_off_by_one(root: Path) -> None:
    f = root / "meta/info.json"
    info = json.loads(f.read_text())
    info["total_frames"] += 1
    f.write_text(json.dumps(info, indent=4))


def _remove_data(root: Path) -> None:
    (root / DATA_1).unlink()


# damage -> (how, the file the first problem names, what it says, episodes a repair keeps)
DAMAGE: dict[str, tuple[Callable[[Path], None], str, str, int]] = {
    "data file cut in half": (_cut_in_half, DATA_1, "no parquet footer", 1),
    "meta/episodes truncated": (_truncate_meta, META_1, "no parquet footer", 1),
    "total_frames off by one": (_frames_off_by_one, "meta/info.json", "total_frames is 21 but", 2),
    "data file missing": (_remove_data, DATA_1, "missing; meta/episodes puts episode 1 there", 1),
}


@pytest.fixture(scope="module")
def intact(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("integrity") / "intact"
    assert collect_main([*COLLECT, "--root", str(root)]) == 0
    return root


@pytest.fixture(params=list(DAMAGE))
def damaged(request: pytest.FixtureRequest, intact: Path, tmp_path: Path) -> tuple[Path, str]:
    root = tmp_path / "damaged"
    shutil.copytree(intact, root)
    DAMAGE[request.param][0](root)
    return root, request.param


@pytest.fixture(autouse=True)
def no_network(monkeypatch: pytest.MonkeyPatch):
    """Any attempt to reach the network (LeRobot re-downloading a file it cannot read) fails the test."""
    attempts: list[object] = []

    def refuse(*args: object, **kwargs: object) -> None:
        attempts.append(args)
        raise OSError("network access in a test")

    monkeypatch.setattr(socket.socket, "connect", refuse)
    monkeypatch.setattr(socket, "getaddrinfo", refuse)
    yield
    assert not attempts, f"network requests: {attempts}"


def _digest(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def _one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


def test_an_intact_dataset_passes_from_its_footers_alone(intact: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    read: list[str] = []

    class Recording(pq.ParquetFile):
        def __init__(self, source: object, *args: object, **kwargs: object) -> None:
            super().__init__(source, *args, **kwargs)
            self.source = str(source)

        def read(self, *args: object, **kwargs: object):  # noqa: ANN202
            read.append(self.source)
            return super().read(*args, **kwargs)

    monkeypatch.setattr(pq, "ParquetFile", Recording)
    report = require_intact(intact)
    assert report.ok and (report.episodes, report.frames, report.intact_episodes) == (2, 20, 2)
    assert report.files == 8  # info, stats, collection record, tasks, 2 meta/episodes and 2 data files
    assert read and not [p for p in read if "/data/" in p], read  # data files: footer statistics only


def test_verify_names_the_file_and_what_a_repair_keeps(damaged: tuple[Path, str],
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    from gpayn_data.inspect import main as inspect_main

    root, name = damaged
    _, path, what, kept = DAMAGE[name]
    report = verify(root)
    assert not report.ok and report.repairable
    assert report.problems[0].path == path and what in report.problems[0].what, report.problems
    assert (report.intact_episodes, report.claimed_episodes) == (kept, 2)
    with pytest.raises(DatasetIntegrityError, match=f"^{root / path}: "):
        require_intact(root)
    assert inspect_main([REPO, "--root", str(root), "--verify"]) == 2
    out, err = capsys.readouterr()
    assert f"  {root / path}: {report.problems[0].what}" in out.splitlines(), out
    assert f"keeps {'episode 0' if kept == 1 else 'episodes 0-1'}" in out, out
    assert _one_error_line(err) == f"error: {root} is damaged: {len(report.problems)} problem" + (
        "s, listed above" if len(report.problems) > 1 else ", listed above")


def test_every_reader_refuses_in_one_line_before_opening_it(damaged: tuple[Path, str], tmp_path: Path,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    from gpayn_data import edit, enrich, export_minari, hub, inspect, migrate, render, visualize
    from gpayn_policies import train
    from gpayn_policies.dataset_buffer import load_transitions
    from gpayn_policies.errors import ReplayBufferError

    root, name = damaged
    path = DAMAGE[name][1]
    before = _digest(root)
    r, out = str(root), tmp_path / "out"
    readers = {
        "inspect": lambda: inspect.main([REPO, "--root", r]),
        "visualize": lambda: visualize.main([REPO, "--root", r, "--out", str(out / "report"), "--no-videos"]),
        "render": lambda: render.main([REPO, "--root", r, "--episode", "0", "--out", str(out / "videos")]),
        "enrich": lambda: enrich.main([REPO, "--root", r, "--clip", "--out-repo", "local/enriched", "--out-root",
                                       str(out / "enriched")]),
        "edit": lambda: edit.main([REPO, "--root", r, "--delete", "0", "--out", str(out / "edited")]),
        "export_minari": lambda: export_minari.main([REPO, "--root", r, "--dataset-id", "gpayn/integrity-v0",
                                                     "--minari-root", str(out / "minari")]),
        "migrate": lambda: migrate.main([REPO, "--root", r, "--out-root", str(out / "migrated")]),
        "hub push": lambda: hub.main(["push", r, REPO, "--hub", str(out / "hub")]),
        "train": lambda: train.main(["--method", "gpayn", "--dataset", REPO, "--dataset-root", r, "--obs", "state",
                                     "--output", str(out / "run")]),
    }
    for reader, run in readers.items():
        assert run() == 2, reader
        line = _one_error_line(capsys.readouterr().err)
        assert line.startswith(f"error: {root / path}: "), (reader, line)
    with pytest.raises(ReplayBufferError, match=f"^{root / path}: "):
        load_transitions(root)
    assert _digest(root) == before and not out.exists()  # nothing read past the check, nothing written


def _per_episode(root: Path):
    """meta/episodes without the columns that say which file holds an episode (and the planner's wall-clock time)."""
    files = sorted((root / "meta/episodes").glob("chunk-*/file-*.parquet"))
    df = pq.read_table(files).to_pandas().sort_values("episode_index").reset_index(drop=True)
    return df.drop(columns=[c for c in df.columns if c.endswith(("chunk_index", "file_index", "grasp_time_s"))])


def _frames(root: Path):
    files = sorted((root / "data").glob("chunk-*/file-*.parquet"))
    return pq.read_table(files).to_pandas().sort_values("index").reset_index(drop=True)


def test_resume_refuses_without_repair_and_with_it_ends_as_an_uninterrupted_run(
        damaged: tuple[Path, str], intact: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root, name = damaged
    _, path, _, kept = DAMAGE[name]
    before = _digest(root)
    assert collect_main([*COLLECT, "--root", str(root), "--resume"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert line.startswith(f"error: cannot resume {root}: {root / path}: "), line
    if kept == 1:
        assert "--repair keeps episode 0 (10 frames) and drops episode 1 (10 frames), which the resumed run records " \
               "again; pass --repair to do it (nothing was changed)" in line, line
    else:
        assert "--repair keeps all episodes 0-1 (20 frames), loses nothing" in line, line
    assert _digest(root) == before  # nothing is deleted without --repair

    assert collect_main([*COLLECT, "--root", str(root), "--resume", "--repair"]) == 0
    capsys.readouterr()
    assert verify(root).ok
    wall_clock = ["grasp_time_s"]  # the grasp planner's measured time, the one value a rerun does not repeat
    assert episodes(root=root).drop(columns=wall_clock).equals(episodes(root=intact).drop(columns=wall_clock))
    for (a, b), n in (((_per_episode(root), _per_episode(intact)), 2), ((_frames(root), _frames(intact)), 20)):
        assert list(a.columns) == list(b.columns) and len(a) == len(b) == n  # LeRobot's episode rows, the frames
        for col in a.columns:
            np.testing.assert_array_equal(np.stack(a[col].to_numpy()), np.stack(b[col].to_numpy()), err_msg=col)
    info, ref = (json.loads((r / "meta/info.json").read_text()) for r in (root, intact))
    assert (info["total_episodes"], info["total_frames"]) == (ref["total_episodes"], ref["total_frames"]) == (2, 20)
    ds = LeRobotDataset(REPO, root=root, video_backend="pyav")
    assert ds.num_episodes == 2 and len(ds.hf_dataset) == 20


def _box(kind: bytes, payload: bytes) -> bytes:
    return struct.pack(">I", 8 + len(payload)) + kind + payload


def test_an_mp4_is_whole_when_its_boxes_end_where_the_file_ends(tmp_path: Path) -> None:
    mp4 = _box(b"ftyp", b"isom" * 4) + _box(b"moov", b"\0" * 40) + _box(b"mdat", b"\1" * 100)
    (tmp_path / "ok.mp4").write_bytes(mp4)
    (tmp_path / "cut.mp4").write_bytes(mp4[:-30])
    (tmp_path / "no_moov.mp4").write_bytes(_box(b"ftyp", b"isom") + _box(b"mdat", b"\1" * 10))
    assert mp4_problem(tmp_path / "ok.mp4") is None
    assert "box 'mdat' at byte 72 runs past the end" in mp4_problem(tmp_path / "cut.mp4")
    assert "no 'moov' box" in mp4_problem(tmp_path / "no_moov.mp4")
