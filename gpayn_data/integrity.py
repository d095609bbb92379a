"""One integrity check of a LeRobot v3.0 dataset folder, run by every gpayn command before anything opens the dataset.

LeRobot does not check: a data file cut in half gives a pyarrow traceback, and a file it cannot read is downloaded
again from the Hugging Face Hub. ``verify(root)`` reads headers, footers and the small index columns of
``meta/episodes`` only, never the frames: every meta file opens (``info.json``, ``stats.json`` and the collection
record parse, ``tasks.parquet`` and ``meta/episodes/*`` have their parquet magic and footer), every data file opens
and holds the declared columns, every referenced video's MP4 boxes end where the file ends, and the counts agree
(``info.json``'s totals, the ``meta/episodes`` rows 0..N-1, each episode's contiguous ``dataset_from_index`` /
``dataset_to_index``, each data file's rows and ``index``/``episode_index`` ranges from its footer statistics).

The ``IntegrityReport`` lists every problem with its file and the episodes a repair keeps (the longest intact prefix).
Readers call ``require_intact(root)`` (``DatasetIntegrityError``: one line naming the file, exit 2);
``inspect --verify`` prints the report; ``gpayn_data.spool.open_for_append`` (``collect --resume``) repairs from it.
"""

from __future__ import annotations

import json
import struct
import time
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow.parquet as pq

from gpayn_data.metadata import COLLECTION_FILE, DatasetError

PARQUET_MAGIC = b"PAR1"
INFO_KEYS = ("total_episodes", "total_frames", "features", "data_path")
EPISODE_COLUMNS = ["episode_index", "length", "dataset_from_index", "dataset_to_index", "data/chunk_index",
                   "data/file_index"]


class DatasetIntegrityError(DatasetError):
    """A dataset file is damaged or missing, or its counts disagree (exit 2, one line naming the file)."""

    def __init__(self, report: IntegrityReport) -> None:
        super().__init__(report.one_line())
        self.report = report


@dataclass(frozen=True)
class Problem:
    path: str
    """The file, relative to the dataset root (``meta/info.json``, ``data/chunk-000/file-001.parquet``)."""
    what: str
    first_episode: int | None = None
    """The first episode it damages (a repair keeps those before it); None: only a counter is wrong."""
    repairable: bool = True
    """False when no repair can fix it (``info.json``, the tasks or the collection record are unreadable)."""

    def __str__(self) -> str:
        return f"{self.path}: {self.what}"


@dataclass
class IntegrityReport:
    root: Path
    problems: list[Problem] = field(default_factory=list)
    episodes: int = 0
    """Episodes with a readable ``meta/episodes`` row, and the frames they span."""
    frames: int = 0
    intact_episodes: int = 0
    """Episodes ``0..intact_episodes-1`` are sound in every file (what a repair keeps), and their frames."""
    intact_frames: int = 0
    claimed_episodes: int = 0
    """The most episodes (frames) anything on disk counts: info.json, meta/episodes or the data files."""
    claimed_frames: int = 0
    files: int = 0
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.problems

    @property
    def repairable(self) -> bool:
        return all(p.repairable for p in self.problems)

    def one_line(self) -> str:
        """The first problem, its file, and where to see the rest."""
        if self.ok:
            return f"{self.root}: intact ({self.episodes} episodes, {self.frames} frames)"
        more = f" (and {len(self.problems) - 1} more problems)" if len(self.problems) > 1 else ""
        return (f"{self.root / self.problems[0].path}: {self.problems[0].what}{more}; the dataset is damaged: "
                f"python -m gpayn_data.inspect REPO --root {self.root} --verify lists every problem")

    def lines(self) -> list[str]:
        """The full report: one problem a line, then what a repair keeps."""
        out = [f"{self.root}: {self.episodes} episodes, {self.frames} frames, {self.files} files checked in "
               f"{self.seconds * 1e3:.0f} ms"]
        if self.ok:
            return [*out, "intact"]
        n = len(self.problems)
        out += [f"{n} problem{'s' if n > 1 else ''}:", *(f"  {self.root / p.path}: {p.what}" for p in self.problems)]
        if not self.repairable:
            return [*out, "not repairable: " + "; ".join(str(p) for p in self.problems if not p.repairable)]
        k, c = self.intact_episodes, self.claimed_episodes
        keeps = f"a repair (collect --resume --repair) keeps {episodes_text(0, k)} ({self.intact_frames} frames)"
        if c <= k:
            return [*out, f"{keeps}, drops nothing and rewrites the counts in meta/info.json and meta/stats.json"]
        return [*out, f"{keeps} and drops {episodes_text(k, c)} ({max(self.claimed_frames - self.intact_frames, 0)} "
                "frames)"]


def episodes_text(start: int, end: int) -> str:
    """``episode 3``, ``episodes 3-7`` or ``no episodes`` for the range ``start..end-1``."""
    if end <= start:
        return "no episodes"
    return f"episode {start}" if end - start == 1 else f"episodes {start}-{end - 1}"


def require_intact(root: str | Path) -> IntegrityReport:
    """``verify(root)``, raising ``DatasetIntegrityError`` (the first problem and its file) unless it is intact; a
    folder without ``meta/info.json`` is "no dataset" (``DatasetError``)."""
    root = Path(root)
    if not (root / "meta/info.json").is_file():
        raise DatasetError(f"no LeRobot dataset at {root} (meta/info.json missing)")
    report = verify(root)
    if not report.ok:
        raise DatasetIntegrityError(report)
    return report


def is_dataset(root: str | Path) -> bool:
    """Whether ``root`` holds a gpayn dataset (a collection record) or a LeRobot one (an ``info.json`` with counters
    and features), damaged or not: what ``hub push`` checks before storing a folder."""
    root = Path(root)
    if (root / COLLECTION_FILE).is_file():
        return True
    try:
        info = json.loads((root / "meta/info.json").read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False
    return isinstance(info, dict) and all(k in info for k in INFO_KEYS)


def _short(exc: BaseException) -> str:
    return " ".join(str(exc).split())[:200] or type(exc).__name__


def _json(root: Path, rel: str, report: IntegrityReport, *, required: bool, repairable: bool) -> object:
    if not (root / rel).is_file():
        if required:
            report.problems.append(Problem(rel, "missing", repairable=repairable))
        return None
    report.files += 1
    try:
        return json.loads((root / rel).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        report.problems.append(Problem(rel, f"does not parse as JSON ({_short(exc)})", repairable=repairable))
        return None


def parquet_footer(path: Path) -> tuple[pq.ParquetFile | None, str | None]:
    """(the opened file, None) of a sound parquet file, or (None, what is wrong): magic bytes at both ends, a footer
    length that fits, a footer that parses. Reads the first and last bytes and the footer only."""
    try:
        size = path.stat().st_size
        if size < 12:
            return None, f"truncated parquet file ({size} bytes)"
        with path.open("rb") as f:
            head = f.read(4)
            f.seek(size - 8)
            tail = f.read(8)
        if head != PARQUET_MAGIC:
            return None, "not a parquet file (no 'PAR1' magic at the start)"
        if tail[4:] != PARQUET_MAGIC:
            return None, (f"no parquet footer ({size} bytes, no 'PAR1' magic at the end): the file is truncated or "
                          "was never finalized")
        if struct.unpack("<I", tail[:4])[0] + 12 > size:
            return None, f"the parquet footer does not fit in the file ({size} bytes): truncated"
        return pq.ParquetFile(path), None
    except OSError as exc:
        return None, f"cannot be read ({_short(exc)})"
    except Exception as exc:  # noqa: BLE001 - pyarrow raises several types for a corrupt footer
        return None, f"corrupt parquet footer ({_short(exc)})"


def _column_range(md: pq.FileMetaData, name: str) -> tuple[int, int] | None:
    """(min, max) of an integer column over all row groups, from the footer's statistics (None: not recorded)."""
    lo = hi = None
    for g in range(md.num_row_groups):
        rg = md.row_group(g)
        cols = [rg.column(c) for c in range(rg.num_columns) if rg.column(c).path_in_schema == name]
        if rg.num_rows and (not cols or cols[0].statistics is None or not cols[0].statistics.has_min_max):
            return None
        if rg.num_rows:
            st = cols[0].statistics
            lo, hi = (st.min, st.max) if lo is None else (min(lo, st.min), max(hi, st.max))
    return None if lo is None else (int(lo), int(hi))


def mp4_problem(path: Path) -> str | None:
    """What is wrong with an MP4's top-level boxes (each box's size must end inside the file, a ``moov`` must be
    there), or None. A truncated video is caught; a corrupt frame inside a whole file is not."""
    try:
        size, pos, boxes = path.stat().st_size, 0, []
        with path.open("rb") as f:
            while pos < size:
                f.seek(pos)
                head = f.read(16)
                n, kind = (struct.unpack(">I", head[:4])[0], head[4:8].decode("latin-1")) if len(head) >= 8 else (0, "")
                if len(head) < 8 or (n == 1 and len(head) < 16):
                    return f"truncated MP4 ({size} bytes: a box header is cut at byte {pos})"
                n = struct.unpack(">Q", head[8:16])[0] if n == 1 else (size - pos if n == 0 else n)
                if n < 8 or pos + n > size:
                    return f"truncated MP4 ({size} bytes: box {kind!r} at byte {pos} runs past the end)"
                boxes.append(kind)
                pos += n
        return None if "moov" in boxes else f"not a complete MP4 (no 'moov' box; boxes: {', '.join(boxes) or 'none'})"
    except OSError as exc:
        return f"cannot be read ({_short(exc)})"


def verify(root: str | Path) -> IntegrityReport:
    """Check the dataset at ``root`` (see the module docstring); never raises for what it finds."""
    t0 = time.perf_counter()
    report = IntegrityReport(Path(root))
    try:
        _verify(report.root, report)
    except Exception as exc:  # noqa: BLE001 - a file this check did not foresee: still one line, not a traceback
        report.problems.append(Problem("meta", f"could not be checked ({type(exc).__name__}: {_short(exc)})",
                                       repairable=False))
    report.seconds = time.perf_counter() - t0
    return report


def _verify(root: Path, report: IntegrityReport) -> None:
    info = _check_meta(root, report)
    if info is None:
        return
    rows, broken = _episode_rows(root, report)
    by_index, prefix = _index_rows(rows, report)
    P = report.problems
    for i, p in enumerate(P):  # an unreadable meta file damages the episodes after the readable ones
        if p.path in broken:
            P[i] = Problem(p.path, p.what, first_episode=len(prefix))
    damaged: set[int] = set()
    data_frames, last_data_episode = _check_data(root, info, by_index, len(prefix), report, damaged)
    _check_videos(root, info, prefix, report, damaged)
    ranges_ok = _check_ranges(prefix, report)
    total_e, total_f = info["total_episodes"], info["total_frames"]
    if total_e != report.episodes:
        P.append(Problem("meta/info.json", f"total_episodes is {total_e} but meta/episodes holds {report.episodes}"))
    if total_f != report.frames:
        P.append(Problem("meta/info.json", f"total_frames is {total_f} but the episodes in meta/episodes hold "
                         f"{report.frames} frames"))
    if data_frames != report.frames and not any(p.path.startswith("data/") for p in P):
        P.append(Problem("data", f"the data files hold {data_frames} frames, meta/episodes {report.frames}"))
    intact = min([len(prefix), ranges_ok, *damaged] + [p.first_episode for p in P if p.first_episode is not None])
    report.intact_episodes, report.intact_frames = intact, sum(int(r["length"]) for r in prefix[:intact])
    report.claimed_episodes = max(total_e, report.episodes, last_data_episode + 1, intact)
    report.claimed_frames = max(total_f, report.frames, data_frames)


def _check_meta(root: Path, report: IntegrityReport) -> dict | None:
    """info.json (returned when usable), stats.json, the collection record and the tasks table."""
    P = report.problems
    info = _json(root, "meta/info.json", report, required=True, repairable=False)
    if info is None:
        return None
    if (not isinstance(info, dict) or any(k not in info for k in INFO_KEYS) or not isinstance(info["features"], dict)
            or not all(isinstance(info[k], int) for k in ("total_episodes", "total_frames"))):
        P.append(Problem("meta/info.json", f"is not LeRobot dataset metadata (needs {', '.join(INFO_KEYS)})",
                         repairable=False))
        return None
    _json(root, "meta/stats.json", report, required=False, repairable=True)
    _json(root, COLLECTION_FILE, report, required=False, repairable=False)
    if (root / "meta/tasks.parquet").is_file():
        report.files += 1
        pf, bad = parquet_footer(root / "meta/tasks.parquet")
        if pf is None:
            P.append(Problem("meta/tasks.parquet", str(bad), repairable=False))
        elif "total_tasks" in info and pf.metadata.num_rows != info["total_tasks"]:
            P.append(Problem("meta/info.json", f"total_tasks is {info['total_tasks']} but meta/tasks.parquet holds "
                             f"{pf.metadata.num_rows} tasks"))
    elif info["total_episodes"] > 0:
        P.append(Problem("meta/tasks.parquet", "missing", repairable=False))
    return info


def _episode_rows(root: Path, report: IntegrityReport) -> tuple[list[dict], list[str]]:
    """The readable rows of ``meta/episodes`` (index columns only) and the files that cannot be read."""
    rows: list[dict] = []
    broken: list[str] = []
    for path in sorted((root / "meta/episodes").glob("chunk-*/file-*.parquet")):
        rel = str(path.relative_to(root))
        report.files += 1
        pf, bad = parquet_footer(path)
        if pf is not None:
            names = pf.schema_arrow.names
            videos = [c for c in names if c.startswith("videos/") and c.endswith(("/chunk_index", "/file_index"))]
            if missing := [c for c in EPISODE_COLUMNS if c not in names]:
                bad = f"lacks LeRobot's episode columns {missing}"
            else:
                try:
                    rows += [{**r, "_file": rel} for r in pf.read(columns=EPISODE_COLUMNS + videos).to_pylist()]
                except Exception as exc:  # noqa: BLE001 - a damaged column chunk
                    bad = f"cannot read its index columns ({_short(exc)})"
        if bad is not None:
            report.problems.append(Problem(rel, bad))  # which episodes it damages: known once the rows are
            broken.append(rel)
    return rows, broken


def _index_rows(rows: list[dict], report: IntegrityReport) -> tuple[dict[int, dict], list[dict]]:
    """Episode index -> its row, and the rows of episodes 0, 1, ... up to the first one that is missing."""
    by_index: dict[int, dict] = {}
    for r in sorted(rows, key=lambda r: int(r["episode_index"])):
        e = int(r["episode_index"])
        if e in by_index:
            report.problems.append(Problem(r["_file"], f"episode {e} is listed twice (also in "
                                           f"{by_index[e]['_file']})", first_episode=e))
        else:
            by_index[e] = r
    prefix = []
    while len(prefix) in by_index:
        prefix.append(by_index[len(prefix)])
    if len(prefix) < len(by_index):
        nxt = min(e for e in by_index if e > len(prefix))
        report.problems.append(Problem("meta/episodes", f"no row for episode {len(prefix)} (the next listed is {nxt})",
                                       first_episode=len(prefix)))
    report.episodes, report.frames = len(by_index), sum(int(r["length"]) for r in by_index.values())
    return by_index, prefix


def _check_data(root: Path, info: dict, by_index: dict[int, dict], n_prefix: int, report: IntegrityReport,
                damaged: set[int]) -> tuple[int, int]:
    """Every data file on disk or referenced opens, holds the declared columns and exactly the frames and episodes
    meta/episodes puts there; returns (frames in the files that open, the highest episode index they hold or -1)."""
    referenced: dict[str, list[dict]] = {}
    for r in (by_index[e] for e in sorted(by_index)):
        chunk, file = int(r["data/chunk_index"]), int(r["data/file_index"])
        referenced.setdefault(str(info["data_path"]).format(chunk_index=chunk, file_index=file), []).append(r)
    on_disk = {str(p.relative_to(root)) for p in (root / "data").glob("chunk-*/file-*.parquet")}
    stored = [k for k, v in info["features"].items() if isinstance(v, dict) and v.get("dtype") != "video"]
    frames, last = 0, -1
    for rel in sorted(on_disk | set(referenced)):
        eps = [int(r["episode_index"]) for r in referenced.get(rel, [])]
        report.files += rel in on_disk
        why, held = _data_file_problem(root, rel, rel in on_disk, referenced.get(rel, []), stored)
        if held is not None:
            frames, last = frames + held[0], max(last, held[2])
        if why is not None:
            first = eps[0] if eps else (held[1] if held is not None and held[1] >= 0 else n_prefix)
            report.problems.append(Problem(rel, why, first_episode=first))
            damaged.update(eps)
    return frames, last


def _data_file_problem(root: Path, rel: str, exists: bool, rows: list[dict], stored: list[str]
                       ) -> tuple[str | None, tuple[int, int, int] | None]:
    """(what is wrong with one data file or None, (its frames, lowest and highest episode) when it opens)."""
    eps = [int(r["episode_index"]) for r in rows]
    label = episodes_text(eps[0], eps[-1] + 1) if eps else ""
    where = f"; meta/episodes puts {label} there" if eps else ""
    pf, bad = parquet_footer(root / rel) if exists else (None, "missing")
    names = set(pf.schema_arrow.names) if pf is not None else set()
    if pf is not None and (missing := [c for c in (*stored, "index", "episode_index") if c not in names]):
        bad = f"lacks the columns {missing} that meta/info.json declares"
    if pf is None or bad is not None:
        return f"{bad}{where}", None
    n = pf.metadata.num_rows
    ep_range, idx_range = _column_range(pf.metadata, "episode_index"), _column_range(pf.metadata, "index")
    if n and (ep_range is None or idx_range is None):  # no statistics in the footer: read the two small columns
        t = pf.read(columns=["episode_index", "index"])
        e_col, i_col = t.column("episode_index").to_pylist(), t.column("index").to_pylist()
        ep_range, idx_range = (min(e_col), max(e_col)), (min(i_col), max(i_col))
    held = (n, ep_range[0], ep_range[1]) if ep_range else (n, -1, -1)
    if not rows:
        what = f" (frames of {episodes_text(ep_range[0], ep_range[1] + 1)})" if ep_range else ""
        return f"is not referenced by meta/episodes{what}", held
    want = sum(int(r["length"]) for r in rows)
    lo, hi = min(int(r["dataset_from_index"]) for r in rows), max(int(r["dataset_to_index"]) for r in rows)
    if n != want:
        return f"holds {n} frames, but meta/episodes puts {want} there ({label})", held
    if idx_range is not None and (idx_range[0] != lo or idx_range[1] + 1 != hi):
        return f"holds frame indices {idx_range[0]}-{idx_range[1]}, but meta/episodes puts {lo}-{hi - 1} there", held
    if ep_range is not None and (ep_range[0] != eps[0] or ep_range[1] != eps[-1]):
        return f"holds episodes {ep_range[0]}-{ep_range[1]}, but meta/episodes puts {label} there", held
    return None, held


def _check_videos(root: Path, info: dict, prefix: list[dict], report: IntegrityReport, damaged: set[int]) -> None:
    """Every video file an episode references exists and is a whole MP4."""
    checked: dict[str, str | None] = {}
    for key in [k for k, v in info["features"].items() if isinstance(v, dict) and v.get("dtype") == "video"]:
        col = f"videos/{key}/chunk_index"
        for r in prefix:
            e = int(r["episode_index"])
            if r.get(col) is None or not info.get("video_path"):
                report.problems.append(Problem(r["_file"], f"episode {e} has no {col}", first_episode=e))
                damaged.add(e)
                continue
            rel = str(info["video_path"]).format(video_key=key, chunk_index=int(r[col]),
                                                 file_index=int(r[f"videos/{key}/file_index"]))
            if rel not in checked:
                report.files += (root / rel).is_file()
                checked[rel] = mp4_problem(root / rel) if (root / rel).is_file() else "missing"
                if checked[rel]:
                    report.problems.append(Problem(rel, f"{checked[rel]}; episode {e} is the first stored there",
                                                   first_episode=e))
            if checked[rel]:
                damaged.add(e)


def _check_ranges(prefix: list[dict], report: IntegrityReport) -> int:
    """Each episode's frames follow the previous one's (from 0, ``to - from == length``); returns the first episode
    that breaks this (or the number of episodes)."""
    end = 0
    for r in prefix:
        e, lo, hi, n = (int(r[k]) for k in ("episode_index", "dataset_from_index", "dataset_to_index", "length"))
        why = None
        if n < 1 or hi - lo != n:
            why = f"episode {e} has length {n} but dataset_from_index..dataset_to_index {lo}..{hi}"
        elif lo != end:
            why = f"episode {e} starts at frame {lo}, the previous one ends at {end} (indices not contiguous)"
        if why:
            report.problems.append(Problem(r["_file"], why, first_episode=e))
            return e
        end = hi
    return len(prefix)
