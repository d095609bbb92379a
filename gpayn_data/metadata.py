"""Per-episode table and collection provenance of a gpayn dataset, kept next to LeRobot's own metadata.

- ``meta/gpayn_episodes.parquet``: one row per episode (object, generator, success, cause, length, seed, return,
  grasp pose, pre-grasp position, object initial pose). It is a readable cache: the same values are stored as
  ``episode.*`` frame features, and ``episodes()`` rebuilds the table from them if the cache is missing or stale
  (e.g. after a LeRobot tool re-indexed the dataset).
- ``meta/gpayn_collection.json``: the collection config, every collection run (code version, time, episodes
  before/after, status), mirrored into ``info.json`` under ``"gpayn"``.
"""

from __future__ import annotations

import datetime as dt
import json
import os
import subprocess
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq

from envs.errors import GpaynError

EPISODES_FILE = "meta/gpayn_episodes.parquet"
COLLECTION_FILE = "meta/gpayn_collection.json"
FORMAT_VERSION = 1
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
    return json.loads(path.read_text()) if path.is_file() else None


def write_collection(root: Path, collection: dict) -> None:
    root = Path(root)
    path = root / COLLECTION_FILE
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(collection, indent=2))
    tmp.replace(path)
    info_path = root / "meta/info.json"
    if info_path.is_file():
        info = json.loads(info_path.read_text())
        info["gpayn"] = {"format_version": FORMAT_VERSION, "config": collection["config"],
                         "runs": len(collection["runs"]), "code_version": collection["runs"][-1]["code_version"]}
        info_path.write_text(json.dumps(info, indent=4))


def start_run(collection: dict | None, config: dict, episodes_before: int) -> dict:
    collection = collection or {"format_version": FORMAT_VERSION, "config": config, "runs": []}
    collection["runs"].append({"code_version": code_version(), "started": _now(), "finished": None,
                               "status": "running", "episodes_before": episodes_before, "episodes_after": None,
                               "config": config})
    return collection


def finish_run(collection: dict, status: str, episodes_after: int) -> None:
    run = collection["runs"][-1]
    run.update(finished=_now(), status=status, episodes_after=episodes_after)


def _now() -> str:
    return dt.datetime.now(dt.UTC).isoformat(timespec="seconds")


def write_episode_table(root: Path, rows: list[dict]) -> None:
    df = pd.DataFrame(rows, columns=COLUMNS)
    path = Path(root) / EPISODES_FILE
    tmp = path.with_suffix(".parquet.tmp")
    df.to_parquet(tmp, index=False)
    tmp.replace(path)


def _total_episodes(root: Path) -> int:
    info = Path(root) / "meta/info.json"
    if not info.is_file():
        raise DatasetError(f"no LeRobot dataset at {root} (meta/info.json missing)")
    return int(json.loads(info.read_text())["total_episodes"])


def _rebuild_from_frames(root: Path) -> pd.DataFrame:
    cols = ["episode_index", "episode.object", "episode.grasp_generator", "episode.success", "episode.cause",
            "episode.length", "episode.seed", "episode.return", "episode.grasp_pose", "episode.pregrasp_position",
            "episode.object_init_pose"]
    files = sorted((Path(root) / "data").glob("chunk-*/file-*.parquet"))
    if not files:
        return pd.DataFrame(columns=COLUMNS)
    parts = [pq.read_table(f, columns=cols).to_pandas() for f in files]
    df = pd.concat(parts).drop_duplicates("episode_index").sort_values("episode_index").reset_index(drop=True)
    out = pd.DataFrame({"episode_index": df["episode_index"]})
    for c in cols[1:]:
        v = df[c]
        name = c.removeprefix("episode.")
        scalar = name in ("success", "length", "seed", "return")
        out[name] = [x[0] if scalar and hasattr(x, "__len__") and not isinstance(x, str) else x for x in v]
    out["grasp_time_s"] = float("nan")
    return out[COLUMNS]


def episodes(repo_id: str | None = None, root: str | Path | None = None) -> pd.DataFrame:
    """The per-episode table of a dataset (one row per episode), from the cache or rebuilt from the frames."""
    if root is None:
        if repo_id is None:
            raise DatasetError("give a repo id or a dataset root")
        root = default_root(repo_id)
    root = Path(root)
    total = _total_episodes(root)
    path = root / EPISODES_FILE
    if path.is_file():
        df = pd.read_parquet(path)
        if len(df) == total and list(df["episode_index"]) == list(range(total)):
            return df
    return _rebuild_from_frames(root)
