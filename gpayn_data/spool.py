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
import pyarrow as pa
import pyarrow.parquet as pq

from envs.errors import GpaynError, writing
from gpayn_data.metadata import read_collection, write_json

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
    if root.exists() and any(root.iterdir()) and _created_but_empty(root):
        log.warning("removing %s: a run was stopped right after creating it (no collection record, no episode)", root)
        shutil.rmtree(root)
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


def _created_but_empty(root: Path) -> bool:
    """What a kill (or a full disk) between LeRobot creating a dataset and the first write of its collection record
    leaves: ``meta/info.json`` (whole or cut) and nothing else, no episode anywhere; nothing of value."""
    held = {str(p.relative_to(root)) for p in root.rglob("*") if p.is_file()}
    return bool(held) and held <= {"meta/info.json", "meta/.info.json.tmp"}


class EpisodeSpool:
    """Finished episodes kept on disk until a finalization makes them durable in the dataset."""

    def __init__(self, root: Path) -> None:
        self.dir = Path(root).parent / f".{Path(root).name}.spool"

    def put(self, index: int, record: EpisodeRecord) -> None:
        """Write episode ``index`` (a temporary file renamed into place: never half a file under its name; a failed
        write, e.g. a full disk, removes its temporary file)."""
        from gpayn_data import faults

        self.dir.mkdir(parents=True, exist_ok=True)
        tmp = self.dir / f".{index:07d}.tmp"
        try:
            with tmp.open("wb") as f, faults.write_site("spool", tmp):
                pickle.dump(record, f, protocol=pickle.HIGHEST_PROTOCOL)
                f.flush()
                os.fsync(f.fileno())
        except BaseException:
            tmp.unlink(missing_ok=True)
            self.release(0)  # the folder goes if that left it empty
            raise
        tmp.replace(self.dir / f"{index:07d}.pkl")

    def _files(self) -> list[tuple[int, Path]]:
        return sorted((int(p.stem), p) for p in self.dir.glob("*.pkl")) if self.dir.is_dir() else []

    def indices(self) -> set[int]:
        """The episode indices the spool holds."""
        return {index for index, _ in self._files()}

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


def open_for_append(root: Path, *, repair: bool = False) -> list[dict] | None:
    """The episode rows of the dataset at ``root``, ready to take more episodes, or None when nothing durable is there
    (no dataset yet, or killed before its first finalization: the folder is removed) and it must be created.

    The dataset is checked first (``gpayn_data.integrity``). The torn tail a hard kill leaves (unfinalized files
    whose episodes are all in the spool) is dropped here: the writer re-adds those episodes, so nothing is lost.
    Any other damage (a finalized file cut or missing, counts that disagree) is repaired only with ``repair``
    (``--repair``): the longest intact prefix of episodes is kept, the rest dropped (the resumed run records them
    again, from the same seeds); without it ``DatasetError`` says, in one line, what the repair would keep and
    lose, and nothing is changed."""
    from gpayn_data.integrity import verify
    from gpayn_data.metadata import episodes, require_current_format

    root = Path(root)
    if not (root / "meta/info.json").is_file():
        held = sorted(str(p.relative_to(root)) for p in root.glob("**/*.parquet")) if root.exists() else []
        if held:  # a dataset that lost its info.json, not one killed while LeRobot created it
            raise GpaynError(f"cannot resume {root}: meta/info.json is missing but {len(held)} parquet files "
                             f"({held[0]}, ...) are there; not repairable (nothing was changed)")
        if root.exists():
            shutil.rmtree(root)
        return None
    require_current_format(root)  # before any repair touches it
    report = verify(root)
    if not report.ok:
        k, c, spooled = report.intact_episodes, report.claimed_episodes, EpisodeSpool(root).indices()
        back = 0  # the dropped episodes the spool still holds: the writer re-adds them
        while k + back < c and k + back in spooled:
            back += 1
        lost = c - k - back
        torn_tail = c > k and lost == 0
        if not report.repairable:
            bad = next(p for p in report.problems if not p.repairable)
            raise GpaynError(f"cannot resume {root}: {root / bad.path}: {bad.what}; not repairable (nothing was "
                             "changed)")
        if not (torn_tail or repair):
            raise GpaynError(f"cannot resume {root}: {_repair_text(report, back, lost)}; pass --repair to do "
                             "it (nothing was changed)")
        kept = repair_dataset(root, report)
        log.warning("repaired %s: %d intact episodes kept, %d to re-add from the spool, %d to record again", root,
                    kept, back, lost)
    if not sorted((root / "meta/episodes").glob("chunk-*/file-*.parquet")):
        log.warning("%s holds no finalized episode; starting it again (finished episodes are in the spool)", root)
        shutil.rmtree(root)
        return None
    return episodes(root=root).to_dict("records")


def _repair_text(report, back: int, lost: int) -> str:  # noqa: ANN001 - an IntegrityReport
    """What is wrong and exactly what ``--repair`` keeps and loses, in one line."""
    from gpayn_data.integrity import episodes_text

    first = report.problems[0]
    more = f" (and {len(report.problems) - 1} more problems)" if len(report.problems) > 1 else ""
    what = f"{report.root / first.path}: {first.what}{more}"
    k, c = report.intact_episodes, report.claimed_episodes
    if c <= k:
        return (f"{what}; --repair keeps all {episodes_text(0, k)} ({report.intact_frames} frames), loses nothing "
                "and rewrites the counts in meta/info.json and meta/stats.json")
    frames = max(report.claimed_frames - report.intact_frames, 0)
    dropped = f"--repair keeps {episodes_text(0, k)} ({report.intact_frames} frames) and drops {episodes_text(k, c)} "
    if not back:
        return f"{what}; {dropped}({frames} frames), which the resumed run records again"
    return (f"{what}; {dropped}({frames} frames): {episodes_text(k, k + back)} come back from the spool, "
            f"{episodes_text(k + back, c)} are lost and recorded again by the resumed run")


def _write_parquet(path: Path, table: pa.Table) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        with writing(tmp):
            pq.write_table(table, tmp)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    tmp.replace(path)


def _keep_episodes_below(path: Path, k: int, sound: bool) -> None:
    """Keep only the rows of episodes ``< k`` in one parquet file (data or meta/episodes); remove it if none is."""
    if not sound:
        log.warning("removing damaged file %s", path)
        path.unlink()
        return
    episode = pq.read_table(path, columns=["episode_index"]).column("episode_index").to_numpy()
    if (episode < k).all():
        return
    if not (episode < k).any():
        log.warning("removing %s (only episodes from %d on: not kept)", path, k)
        path.unlink()
        return
    log.warning("dropping episodes >= %d from %s", k, path)
    table = pq.read_table(path)
    _write_parquet(path, table.filter(pa.array(episode < k)))


def repair_dataset(root: Path, report=None) -> int:  # noqa: ANN001 - an IntegrityReport (default: verify(root))
    """Keep the intact episodes ``0..report.intact_episodes-1`` of a damaged dataset (e.g. the unfinalized tail a
    hard kill leaves) and drop everything else; returns the number of episodes kept (-1: nothing to repair).

    Damaged parquet files (data and episode metadata) are deleted, sound ones that also hold later episodes are
    rewritten without them, data and video files that no kept episode references are deleted; ``info.json``
    counters and ``stats.json`` are recomputed from what is left.
    """
    from lerobot.datasets.compute_stats import aggregate_stats
    from lerobot.datasets.utils import write_stats

    from gpayn_data.integrity import parquet_footer, verify
    from gpayn_data.lerobot_atomic import make_lerobot_metadata_atomic

    make_lerobot_metadata_atomic()  # ``write_stats`` below: never half a stats.json
    root = Path(root)
    report = report if report is not None else verify(root)
    if report.ok:
        return -1
    if not report.repairable:
        bad = next(p for p in report.problems if not p.repairable)
        raise GpaynError(f"cannot repair {root}: {root / bad.path}: {bad.what}")
    k = report.intact_episodes
    for p in sorted((root / "meta/episodes").glob("chunk-*/file-*.parquet")) + sorted(
            (root / "data").glob("chunk-*/file-*.parquet")):
        _keep_episodes_below(p, k, parquet_footer(p)[1] is None)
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
    write_json(info_path, info, indent=4)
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
