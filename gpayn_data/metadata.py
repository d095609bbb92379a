"""Per-episode table and collection provenance of a gpayn dataset, kept next to LeRobot's own metadata.

- Per-episode values (object, generator, success, cause, length, seed, return, grasp pose, pre-grasp position,
  object initial pose, grasp planning time) are stored once, as ``gpayn/<name>`` columns of LeRobot's per-episode
  table ``meta/episodes/chunk-*/file-*.parquet``, where LeRobot v3.0 keeps per-episode data (next to ``length``,
  ``tasks`` and the episode's stats). LeRobot 0.4.4's ``save_episode`` has no argument for them, so the writer adds
  them to the metadata dict it hands to ``LeRobotDatasetMetadata.save_episode`` (``episode_metadata``, which is
  written as columns verbatim; ``with_episode_columns``). They load back in ``LeRobotDatasetMetadata.episodes`` and
  survive ``aggregate_datasets`` (our ``--workers`` merge); LeRobot's ``delete_episodes``/``split_dataset`` rebuild
  the table from a fixed key set and drop them, which ``episodes()`` reports.
- ``meta/gpayn_collection.json``: the collection config, every collection run (code version, time, episodes
  before/after, status), mirrored into ``info.json`` under ``"gpayn"``. Per-run, not per-episode.

Format versions: 1 = object estimate inside ``observation.state`` and 11 ``episode.*`` frame columns plus
``meta/gpayn_episodes.parquet``; 2 = this layout. Version-1 datasets are refused with the command that migrates them
(``python -m gpayn_data.migrate``).
"""

from __future__ import annotations

import contextlib
import datetime as dt
import json
import os
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq

from envs.errors import GpaynError

LEGACY_EPISODES_FILE = "meta/gpayn_episodes.parquet"
"""Format 1's per-episode table (read only by ``gpayn_data.migrate``)."""
COLLECTION_FILE = "meta/gpayn_collection.json"
FORMAT_VERSION = 3
EPISODE_PREFIX = "gpayn/"
"""Prefix of our columns in ``meta/episodes`` (LeRobot's own use ``data/``, ``videos/``, ``stats/``, ``meta/``)."""
COLUMNS = ["episode_index", "object", "grasp_generator", "success", "cause", "length", "seed", "return",
           "grasp_pose", "pregrasp_position", "object_init_pose", "grasp_time_s"]


class DatasetError(GpaynError):
    """A dataset is missing, malformed, or does not match what the caller expects."""


def default_root(repo_id: str) -> Path:
    """``$HF_LEROBOT_HOME/<repo_id>`` when that variable is set, else ``./datasets/<repo_id>``."""
    home = os.environ.get("HF_LEROBOT_HOME")
    return (Path(home) if home else Path("datasets")) / repo_id


def code_version() -> str:
    """gpayn version plus the git commit of the source tree, when it is a git checkout."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        v = version("gpayn")
    except PackageNotFoundError:
        v = "0+unknown"
    try:
        sha = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=Path(__file__).parent, text=True,
                             capture_output=True, timeout=5, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=Path(__file__).parent,
                               text=True, capture_output=True, timeout=5).stdout.strip()
        return f"{v}+g{sha}{'.dirty' if dirty else ''}"
    except (OSError, subprocess.SubprocessError):
        return v


def read_collection(root: Path) -> dict | None:
    path = Path(root) / COLLECTION_FILE
    return _read_json(path) if path.is_file() else None


def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DatasetError(f"{path} does not parse as JSON ({exc}): the dataset is damaged") from None


def write_json(path: Path, data: object, indent: int = 2) -> None:
    """Replace ``path`` by ``data`` as JSON atomically: a temporary file renamed over it, so a full disk or a kill
    leaves the old file or the new one, never half of one (a failed write removes the temporary file)."""
    from gpayn_data import faults

    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        with faults.write_site("collection", path, path.parent.parent.name):
            tmp.write_text(json.dumps(data, indent=indent))
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    tmp.replace(path)


def write_collection(root: Path, collection: dict) -> None:
    """``meta/gpayn_collection.json`` and its mirror in ``info.json``, each replaced atomically."""
    root = Path(root)
    write_json(root / COLLECTION_FILE, collection)
    info_path = root / "meta/info.json"
    if info_path.is_file():
        info = json.loads(info_path.read_text())
        info["gpayn"] = {"format_version": FORMAT_VERSION, "config": collection["config"],
                         "runs": len(collection["runs"]), "code_version": collection["runs"][-1]["code_version"]}
        write_json(info_path, info, indent=4)


def new_collection(config: dict) -> dict:
    """The collection record of a dataset that has no run yet."""
    return {"format_version": FORMAT_VERSION, "config": config, "runs": []}


def start_run(collection: dict | None, config: dict, episodes_before: int) -> dict:
    collection = collection or new_collection(config)
    collection["runs"].append({"code_version": code_version(), "started": _now(), "finished": None,
                               "status": "running", "episodes_before": episodes_before, "episodes_after": None,
                               "config": config})
    return collection


def claim_clip(collection: dict, identity: str, root: Path | str) -> dict:
    """Record which CLIP made the dataset's features (``envs.perception.clip_flare.clip_identity``), or refuse, in
    one line, to add features of another CLIP to it; returns ``collection``."""
    have = collection.get("clip")
    if have is not None and have != identity:
        raise DatasetError(f"{root} holds CLIP features of {have}; this run's CLIP is {identity}: features of two "
                           "CLIPs cannot be mixed (use the same weights, e.g. GPAYN_CLIP_WEIGHTS, or a new dataset)")
    collection["clip"] = identity
    return collection


def finish_run(collection: dict, status: str, episodes_after: int) -> None:
    run = collection["runs"][-1]
    run.update(finished=_now(), status=status, episodes_after=episodes_after)


def _now() -> str:
    return dt.datetime.now(dt.UTC).isoformat(timespec="seconds")


def episode_columns(row: dict) -> dict:
    """One episode row -> its ``meta/episodes`` columns, with fixed Python types (one parquet schema per file)."""
    return {
        f"{EPISODE_PREFIX}object": str(row["object"]),
        f"{EPISODE_PREFIX}grasp_generator": str(row["grasp_generator"]),
        f"{EPISODE_PREFIX}success": bool(row["success"]),
        f"{EPISODE_PREFIX}cause": str(row["cause"]),
        f"{EPISODE_PREFIX}length": int(row["length"]),
        f"{EPISODE_PREFIX}seed": int(row["seed"]),
        f"{EPISODE_PREFIX}return": float(row["return"]),
        f"{EPISODE_PREFIX}grasp_pose": [float(x) for x in row["grasp_pose"]],
        f"{EPISODE_PREFIX}pregrasp_position": [float(x) for x in row["pregrasp_position"]],
        f"{EPISODE_PREFIX}object_init_pose": [float(x) for x in row["object_init_pose"]],
        f"{EPISODE_PREFIX}grasp_time_s": float(row["grasp_time_s"]),
    }


@contextlib.contextmanager
def with_episode_columns(ds, row: dict) -> Iterator[None]:  # noqa: ANN001 - a LeRobotDataset
    """Within the block, ``ds.save_episode()`` also writes ``row`` as ``gpayn/*`` columns of ``meta/episodes``.

    LeRobot hands ``LeRobotDatasetMetadata.save_episode`` an ``episode_metadata`` dict that becomes columns of the
    episode's row; the public method is wrapped on this one metadata object for the duration of the block."""
    meta = ds.meta
    original = meta.save_episode
    extra = episode_columns(row)

    def save_episode(episode_index: int, episode_length: int, episode_tasks: list[str], episode_stats: dict,
                     episode_metadata: dict) -> None:
        original(episode_index, episode_length, episode_tasks, episode_stats, {**episode_metadata, **extra})

    meta.save_episode = save_episode
    try:
        yield
    finally:
        del meta.save_episode  # back to the class's method


def _total_episodes(root: Path) -> int:
    info = Path(root) / "meta/info.json"
    if not info.is_file():
        raise DatasetError(f"no LeRobot dataset at {root} (meta/info.json missing)")
    return int(_read_json(info)["total_episodes"])


def format_version(root: Path) -> int | None:
    """The gpayn format of the dataset at ``root`` (None: not a gpayn dataset)."""
    collection = read_collection(root)
    if collection is None:
        return None
    return int(collection.get("format_version", 1))


def migrate_hint(root: Path) -> str:
    return (f"python -m gpayn_data.migrate REPO --root {root} --out-root NEW_DIR "
            "(writes a migrated copy; the original is left as it is)")


def require_current_format(root: Path) -> None:
    """Refuse (one line, with the command that fixes it) a gpayn dataset written in an older format."""
    version = format_version(root)
    if version is not None and version != FORMAT_VERSION:
        raise DatasetError(f"{root} is a gpayn format-{version} dataset; this gpayn reads format {FORMAT_VERSION}: "
                           f"migrate it with {migrate_hint(root)}")


def episodes(repo_id: str | None = None, root: str | Path | None = None, *, check_format: bool = True
             ) -> pd.DataFrame:
    """The per-episode table of a dataset (one row per episode), from the ``gpayn/*`` columns of ``meta/episodes``
    (``check_format=False``: also of an older format that keeps them there, for the migration)."""
    if root is None:
        if repo_id is None:
            raise DatasetError("give a repo id or a dataset root")
        root = default_root(repo_id)
    root = Path(root)
    total = _total_episodes(root)
    if check_format:
        require_current_format(root)
    files = sorted((root / "meta/episodes").glob("chunk-*/file-*.parquet"))
    if not files:
        return pd.DataFrame(columns=COLUMNS)
    wanted = [f"{EPISODE_PREFIX}{c}" for c in COLUMNS[1:]]
    parts = []
    for f in files:
        names = pq.read_schema(f).names
        missing = [c for c in wanted if c not in names]
        if missing:
            raise DatasetError(f"{f} lacks the per-episode columns {missing} (a LeRobot tool such as delete_episodes "
                               "or split_dataset rebuilt meta/episodes without them)")
        parts.append(pq.read_table(f, columns=["episode_index", *wanted]).to_pandas())
    df = pd.concat(parts).sort_values("episode_index").reset_index(drop=True)
    df.columns = [c.removeprefix(EPISODE_PREFIX) for c in df.columns]
    if len(df) != total or list(df["episode_index"]) != list(range(total)):
        raise DatasetError(f"{root}: meta/episodes holds episodes {list(df['episode_index'])[:5]}... but info.json "
                           f"counts {total}")
    for c in ("grasp_pose", "pregrasp_position", "object_init_pose"):
        df[c] = [list(map(float, v)) for v in df[c]]
    return df[COLUMNS]
