"""Migrate an older gpayn dataset (format 1 or 2) to the current format 3, into a new folder (the source is only
read).

- Format 1 kept the grasp generator's object estimate inside ``observation.state`` (23 values) and the per-episode
  constants three times: 11 ``episode.*`` frame columns, ``meta/gpayn_episodes.parquet`` and the collection json.
  Format 2 splits the state into ``observation.state`` (robot, 20) and ``observation.environment_state`` (object
  estimate, 3), the same for the ``next.`` pair, and keeps the per-episode values once, as ``gpayn/*`` columns of
  ``meta/episodes`` (``gpayn_data.metadata``). That step rewrites parquet files column by column: every frame value,
  per-episode stat and video file is carried over unchanged (videos are copied, not re-encoded).
- Format 3 adds the Markov state's elements (the hand's 6-D orientation, the IK target's offset, the object's pose
  in the hand frame and its height: ``envs.observation``), made by exact replay of every episode
  (``gpayn_data.migrate_replay``; ~1 s per 600-frame episode here). The old elements are checked bit for bit.

    python -m gpayn_data.migrate local/004_sugar_box__superquadric \\
        --root datasets/local/004_sugar_box__superquadric --out-root datasets/local/004_sugar_box__superquadric_v3
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from envs.errors import GpaynError, cli_main
from gpayn_data import features as F
from gpayn_data.metadata import (
    COLUMNS,
    FORMAT_VERSION,
    LEGACY_EPISODES_FILE,
    default_root,
    episode_columns,
    format_version,
    read_collection,
    write_collection,
)

LEGACY_EPISODE_KEYS = ("episode.object", "episode.grasp_generator", "episode.cause", "episode.success",
                       "episode.seed", "episode.length", "episode.return", "episode.grasp_pose",
                       "episode.pregrasp_position", "episode.object_init_pose")
"""Format 1's per-frame copies of the per-episode values (dropped by the migration)."""
SPLITS = {F.STATE: (F.STATE, F.ENV_STATE), F.NEXT_STATE: (F.NEXT_STATE, F.NEXT_ENV_STATE)}
"""Format-1 23-d column -> its (robot, environment) format-2 columns."""


def upgrade_frame(frame: dict) -> dict:
    """A frame as an older gpayn recorded it (e.g. in a spool left by an interrupted collection) -> today's frame,
    or a ``GpaynError`` when that needs a replay: a spooled frame lacks the format-3 elements, which only the
    episode's re-simulation gives (the spool is left on disk; finish that collection with the gpayn that started
    it, then migrate the dataset)."""
    if F.ENV_STATE not in frame and F.STATE in frame:  # format 1: the object estimate inside the state
        out = {k: v for k, v in frame.items() if k not in LEGACY_EPISODE_KEYS and k not in SPLITS}
        n = len(F.LEGACY_STATE_NAMES)
        for key, (robot, env) in SPLITS.items():
            out[robot], out[env] = frame[key][:n], frame[key][n:]
        frame = out
    if F.STATE in frame and len(frame[F.STATE]) != len(F.STATE_NAMES):
        raise GpaynError(f"a spooled episode was recorded by an older gpayn ({len(frame[F.STATE])}-value "
                         f"{F.STATE}, this gpayn records {len(F.STATE_NAMES)}): finish that collection with the "
                         "gpayn that started it, then run python -m gpayn_data.migrate (the spool is kept)")
    return frame


def _split(values: list, n: int) -> tuple[list, list]:
    """A list-like value of 23 numbers -> (first ``n``, rest), as lists (per-episode stats, aggregated stats)."""
    arr = np.asarray(values)
    return arr[:n].tolist(), arr[n:].tolist()


def _list_column(arr: np.ndarray) -> pa.Array:
    """(N, D) float32 -> a parquet list<float> column, as LeRobot writes vectors."""
    flat = pa.array(np.ascontiguousarray(arr, dtype=np.float32).ravel())
    offsets = pa.array(np.arange(0, arr.size + 1, arr.shape[1], dtype=np.int32))
    return pa.ListArray.from_arrays(offsets, flat)


def _legacy_table(root: Path, n_episodes: int) -> pd.DataFrame:
    """Format 1's per-episode table: its cache when complete, else rebuilt from the ``episode.*`` frame columns."""
    path = root / LEGACY_EPISODES_FILE
    if path.is_file():
        df = pd.read_parquet(path)
        if list(df["episode_index"]) == list(range(n_episodes)):
            return df
    files = sorted((root / "data").glob("chunk-*/file-*.parquet"))
    df = pd.concat([pq.read_table(f, columns=["episode_index", *LEGACY_EPISODE_KEYS]).to_pandas() for f in files])
    df = df.drop_duplicates("episode_index").sort_values("episode_index").reset_index(drop=True)
    out = pd.DataFrame({"episode_index": df["episode_index"]})
    for key in LEGACY_EPISODE_KEYS:
        name = key.removeprefix("episode.")
        scalar = name in ("success", "length", "seed", "return")
        out[name] = [v[0] if scalar and not isinstance(v, str) and hasattr(v, "__len__") else v for v in df[key]]
    out["grasp_time_s"] = float("nan")
    return out[COLUMNS]


def _migrate_data(path: Path, n: int) -> None:
    table = pq.read_table(path)
    cols: dict[str, pa.Array] = {}
    for name in table.column_names:
        if name in LEGACY_EPISODE_KEYS:
            continue
        if name in SPLITS:
            col = table.column(name).combine_chunks()
            arr = col.flatten().to_numpy(zero_copy_only=False).reshape(len(col), -1)
            robot, env = SPLITS[name]
            cols[robot], cols[env] = _list_column(arr[:, :n]), _list_column(arr[:, n:])
            continue
        cols[name] = table.column(name)
    order = [c for c in _feature_order(table.column_names) if c in cols]
    pq.write_table(pa.table({c: cols[c] for c in order}), path, compression="snappy")


def _feature_order(names: list[str]) -> list[str]:
    out = []
    for name in names:
        out.extend(SPLITS.get(name, (name,)))
    return out


def _migrate_episodes(path: Path, n: int, table: pd.DataFrame) -> None:
    eps = pq.read_table(path).to_pandas()
    eps = eps[[c for c in eps.columns if not any(c.startswith(f"stats/{k}/") for k in LEGACY_EPISODE_KEYS)]]
    out: dict[str, list] = {}
    for col in eps.columns:
        if col.startswith("stats/") and col.split("/")[1] in SPLITS:
            _, feat, stat = col.split("/", 2)
            robot, env = SPLITS[feat]
            if stat == "count":
                out[f"stats/{robot}/{stat}"] = out[f"stats/{env}/{stat}"] = list(eps[col])
            else:
                pairs = [_split(v, n) for v in eps[col]]
                out[f"stats/{robot}/{stat}"] = [p[0] for p in pairs]
                out[f"stats/{env}/{stat}"] = [p[1] for p in pairs]
        else:
            out[col] = list(eps[col])
    rows = table.set_index("episode_index").loc[list(eps["episode_index"])].reset_index()
    extra = [episode_columns(r) for r in rows.to_dict("records")]
    for key in extra[0] if extra else ():
        out[key] = [e[key] for e in extra]
    out = {k: [v.tolist() if isinstance(v, np.ndarray) else v for v in vals] for k, vals in out.items()}
    pq.write_table(pa.Table.from_pydict(out), path, compression="snappy")


def _migrate_info_and_stats(root: Path, n: int) -> None:
    info_path, stats_path = root / "meta/info.json", root / "meta/stats.json"
    info = json.loads(info_path.read_text())
    feats: dict[str, dict] = {}
    legacy = {F.STATE: F.LEGACY_STATE_NAMES, F.NEXT_STATE: F.LEGACY_STATE_NAMES,
              F.ENV_STATE: F.LEGACY_ENV_STATE_NAMES, F.NEXT_ENV_STATE: F.LEGACY_ENV_STATE_NAMES}
    for key, feat in info["features"].items():
        if key in LEGACY_EPISODE_KEYS:
            continue
        if key in SPLITS:
            for new in SPLITS[key]:
                feats[new] = {"dtype": "float32", "shape": [len(legacy[new])], "names": list(legacy[new])}
            continue
        feats[key] = feat
    info["features"] = feats
    info_path.write_text(json.dumps(info, indent=4))
    if stats_path.is_file():
        stats = json.loads(stats_path.read_text())
        new: dict[str, dict] = {}
        for key, st in stats.items():
            if key in LEGACY_EPISODE_KEYS:
                continue
            if key in SPLITS:
                robot, env = SPLITS[key]
                new[robot], new[env] = {}, {}
                for stat, v in st.items():
                    if stat == "count":
                        new[robot][stat] = new[env][stat] = v
                    else:
                        new[robot][stat], new[env][stat] = _split(v, n)
                continue
            new[key] = st
        stats_path.write_text(json.dumps(new, indent=4))


def _upgrade_to_v2(tmp: Path, source: Path, total_episodes: int) -> None:
    """Format 1 -> 2 on the copy at ``tmp`` (column splits; nothing re-simulated)."""
    n = len(F.LEGACY_STATE_NAMES)
    table = _legacy_table(source, total_episodes)
    for path in sorted((tmp / "data").glob("chunk-*/file-*.parquet")):
        _migrate_data(path, n)
    for path in sorted((tmp / "meta/episodes").glob("chunk-*/file-*.parquet")):
        _migrate_episodes(path, n, table)
    _migrate_info_and_stats(tmp, n)
    (tmp / LEGACY_EPISODES_FILE).unlink(missing_ok=True)


def check_source(root: Path, out_root: Path) -> tuple[int, dict]:
    """(its gpayn format, its info.json) of a dataset that ``migrate`` can convert into ``out_root``; otherwise
    ``GpaynError`` with one line (before anything is read beyond the metadata, or copied)."""
    root, out_root = Path(root), Path(out_root)
    if not (root / "meta/info.json").is_file():
        raise GpaynError(f"no LeRobot dataset at {root} (meta/info.json missing)")
    from gpayn_data.integrity import require_intact

    require_intact(root)  # a damaged file: one line naming it
    version = format_version(root)
    if version is None:
        raise GpaynError(f"{root} is not a gpayn dataset (no meta/gpayn_collection.json)")
    if version == FORMAT_VERSION:
        raise GpaynError(f"{root} is already gpayn format {FORMAT_VERSION}; nothing to migrate")
    if version not in (1, 2):
        raise GpaynError(f"{root} is gpayn format {version}; this command migrates formats 1 and 2")
    if out_root.exists() or out_root.resolve() == root.resolve():
        raise GpaynError(f"{out_root} exists; choose a new --out-root (the source is never changed in place)")
    info = json.loads((root / "meta/info.json").read_text())
    state = info["features"].get(F.STATE, {})
    if version == 1 and state.get("names") != F.LEGACY_STATE_NAMES + F.LEGACY_ENV_STATE_NAMES:
        raise GpaynError(f"{root}: {F.STATE} names {state.get('names')} are not format 1's")
    return version, info


def migrate(root: Path, out_root: Path, on_episode: Callable[[int], None] | None = None) -> Path:
    """Write the current-format copy of the older gpayn dataset at ``root`` to ``out_root`` (which must not exist);
    ``on_episode(k)`` is called as each episode is replayed."""
    from gpayn_data.migrate_replay import upgrade_to_v3

    root, out_root = Path(root), Path(out_root)
    version, info = check_source(root, out_root)
    tmp = out_root.parent / f".{out_root.name}.migrating"
    if tmp.exists():
        shutil.rmtree(tmp)
    shutil.copytree(root, tmp)
    steps = []
    if version == 1:
        _upgrade_to_v2(tmp, root, int(info["total_episodes"]))
        steps.append((1, 2))
        write_collection(tmp, {**read_collection(tmp), "format_version": 2})
    upgrade_to_v3(tmp, on_episode)
    steps.append((2, 3))
    collection = read_collection(tmp)
    collection["format_version"] = FORMAT_VERSION
    when = dt.datetime.now(dt.UTC).isoformat(timespec="seconds")
    for a, b in steps:
        collection.setdefault("migrations", []).append({"from": a, "to": b, "source": str(root), "time": when})
    write_collection(tmp, collection)
    out_root.parent.mkdir(parents=True, exist_ok=True)
    tmp.replace(out_root)
    return out_root


@cli_main(usage=(OSError,))
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gpayn_data.migrate", description=__doc__.splitlines()[0])
    ap.add_argument("repo", help="repo id of the dataset to migrate, e.g. local/icub_sugar (only read)")
    ap.add_argument("--root", type=Path, default=None, help="its directory (default datasets/<repo>)")
    ap.add_argument("--out-root", type=Path, required=True, help="directory of the migrated copy (must not exist)")
    a = ap.parse_args(argv)
    from tqdm import tqdm

    root = a.root or default_root(a.repo)
    total = int(check_source(root, a.out_root)[1]["total_episodes"])  # refusals come before the progress bar
    with tqdm(total=total, unit="episode", desc="replay", dynamic_ncols=True) as bar:
        out = migrate(root, a.out_root, lambda _k: bar.update())
    print(f"migrated {a.repo} to gpayn format {FORMAT_VERSION}: {out}")  # noqa: T201 - the CLI's result
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
