"""The crash-safety half of writing a dataset: the spool of finished episodes, and repair after a hard kill.

Every finished episode is first written to a *spool* next to the dataset (``.<name>.spool/<index>.pkl``, atomically)
and removed from it only once a finalization made it durable in the dataset (``gpayn_data.writer``). After a hard
kill (SIGKILL, power loss), ``open_for_append`` drops the dataset's unfinalized tail (``repair_dataset``; before the
first finalization that is the whole folder), and the writer re-adds the spooled episodes, in order, before recording
new ones. ``existing_collection`` is the first step of every command that writes a dataset (collect, enrich).
"""

from __future__ import annotations

import json
import logging
import os
import pickle
import shutil
from pathlib import Path
from typing import TYPE_CHECKING

import pandas as pd
import pyarrow.parquet as pq

from envs.errors import GpaynError
from gpayn_data.metadata import read_collection

if TYPE_CHECKING:
    from gpayn_data.recorder import EpisodeRecord

log = logging.getLogger(__name__)


def existing_collection(root: Path, *, resume: bool, run: str, choose: str) -> dict | None:
    """The collection record of the gpayn dataset at ``root``, or None when there is none yet.

    An empty ``root`` is removed (LeRobot creates the folder itself). Refused: a spool that an interrupted ``run``
    left, without ``resume`` (it holds finished episodes), and a folder that is not a gpayn dataset (``choose``
    names the options that pick another one). Whether an existing dataset may be continued is the caller's call.
    """
    root = Path(root)
    if root.exists() and any(root.iterdir()):
        collection = read_collection(root)
        if collection is None:
            raise GpaynError(f"{root} exists but is not a gpayn dataset; choose another {choose}")
        return collection
    if root.exists():
        root.rmdir()
    spool = EpisodeSpool(root).dir
    if spool.is_dir() and not resume:
        raise GpaynError(f"{spool} holds finished episodes of an interrupted {run}; pass --resume to keep them (or "
                         "remove that folder to start over)")
    return None


class EpisodeSpool:
    """Finished episodes kept on disk until a finalization makes them durable in the dataset."""

    def __init__(self, root: Path) -> None:
        self.dir = Path(root).parent / f".{Path(root).name}.spool"

    def put(self, index: int, record: EpisodeRecord) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)
        tmp = self.dir / f".{index:07d}.tmp"
        with tmp.open("wb") as f:
            pickle.dump(record, f, protocol=pickle.HIGHEST_PROTOCOL)
            f.flush()
            os.fsync(f.fileno())
        tmp.replace(self.dir / f"{index:07d}.pkl")

    def _files(self) -> list[tuple[int, Path]]:
        return sorted((int(p.stem), p) for p in self.dir.glob("*.pkl")) if self.dir.is_dir() else []

    def pending(self, start: int) -> list[EpisodeRecord]:
        """The spooled episodes ``start, start + 1, ...`` (stopping at the first gap)."""
        out = []
        for index, path in self._files():
            if index < start:
                continue
            if index != start + len(out):
                break
            with path.open("rb") as f:
                out.append(pickle.load(f))  # noqa: S301 - our own files, written by ``put``
        return out

    def release(self, below: int) -> None:
        """Forget the episodes ``< below`` (finalized); the folder goes when it is empty."""
        for index, path in self._files():
            if index < below:
                path.unlink()
        if self.dir.is_dir() and not any(self.dir.iterdir()):
            self.dir.rmdir()


def open_for_append(root: Path) -> list[dict] | None:
    """The episode rows of the dataset at ``root`` after dropping its unfinalized tail, or None when nothing durable
    is there (no dataset yet, or killed before its first finalization: the folder is removed) and it must be
    created. The spool, outside the folder, keeps the finished episodes either way."""
    from gpayn_data.metadata import episodes, require_current_format

    root = Path(root)
    if (root / "meta/info.json").is_file():
        require_current_format(root)  # before any repair touches it
    if not (root / "meta/info.json").is_file():
        if root.exists():
            shutil.rmtree(root)
        return None
    kept = repair_dataset(root)
    if kept >= 0:
        log.warning("repaired %s after an unclean stop: %d finalized episodes kept", root, kept)
    if not sorted((root / "meta/episodes").glob("chunk-*/file-*.parquet")):
        log.warning("%s holds no finalized episode; starting it again (finished episodes are in the spool)", root)
        shutil.rmtree(root)
        return None
    return episodes(root=root).to_dict("records")


def _parquet_ok(path: Path) -> bool:
    try:
        pq.ParquetFile(path)
        return True
    except Exception:  # noqa: BLE001 - any read failure means a broken file
        return False


def repair_dataset(root: Path) -> int:
    """Drop the unfinalized tail of a dataset left by a hard kill; returns the number of episodes kept.

    Footer-less parquet files (data and episode metadata) are deleted, together with data and video files that no
    remaining episode references; ``info.json`` counters and ``stats.json`` are recomputed from what is left.
    """
    from lerobot.datasets.compute_stats import aggregate_stats
    from lerobot.datasets.utils import write_stats

    root = Path(root)
    broken = [p for p in sorted(root.glob("**/*.parquet")) if p.parent.name != "meta" and not _parquet_ok(p)]
    if not broken:
        return -1
    for p in broken:
        log.warning("removing unfinalized file %s", p)
        p.unlink()
    meta_files = sorted((root / "meta/episodes").glob("chunk-*/file-*.parquet"))
    eps = pd.concat([pd.read_parquet(p) for p in meta_files]) if meta_files else pd.DataFrame()
    eps = eps.sort_values("episode_index").reset_index(drop=True) if len(eps) else eps
    keep = set()
    if len(eps):
        keep = {("data", int(c), int(f)) for c, f in zip(eps["data/chunk_index"], eps["data/file_index"], strict=True)}
    for p in sorted((root / "data").glob("chunk-*/file-*.parquet")):
        c, f = int(p.parent.name.split("-")[1]), int(p.stem.split("-")[1])
        if ("data", c, f) not in keep:
            log.warning("removing data file without episode metadata %s", p)
            p.unlink()
    video_cols = [c for c in eps.columns if c.startswith("videos/") and c.endswith("/chunk_index")]
    for col in video_cols:
        key = col.removeprefix("videos/").removesuffix("/chunk_index")
        used = {(int(c), int(f)) for c, f in zip(eps[col], eps[f"videos/{key}/file_index"], strict=True)}
        for p in sorted((root / "videos" / key).glob("chunk-*/file-*.mp4")):
            if (int(p.parent.name.split("-")[1]), int(p.stem.split("-")[1])) not in used:
                p.unlink()
    info_path = root / "meta/info.json"
    info = json.loads(info_path.read_text())
    n = len(eps)
    info["total_episodes"] = n
    info["total_frames"] = int(eps["length"].sum()) if n else 0
    info["splits"] = {"train": f"0:{n}"}
    info_path.write_text(json.dumps(info, indent=4))
    if n:
        per_episode = []
        for _, row in eps.iterrows():
            stats: dict = {}
            for col in eps.columns:
                if col.startswith("stats/"):
                    _, feat, stat = col.split("/", 2)
                    stats.setdefault(feat, {})[stat] = row[col]
            per_episode.append(stats)
        write_stats(aggregate_stats(per_episode), root)
    return n
