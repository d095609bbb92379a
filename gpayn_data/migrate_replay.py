"""Format 2 -> 3, in place on a copy: the new observation elements are made by exact replay, not by re-collection.

Format 3 adds to ``observation.state`` the hand's 6-D orientation and the IK target's offset (20 -> 32 values) and to
``observation.environment_state`` the object's pose in the hand frame and its height above the table (3 -> 13), the
same for the ``next.`` pair (``envs.observation``). A dataset stores each episode's seed and actions and the
simulation is deterministic, so every episode is re-simulated (``render.replay``: each step's stored 23 values are
checked bit for bit) and the full record of every state is written in place of the old four columns. Every other
column, every video and every other per-episode value is carried over unchanged; the four columns' per-episode and
global stats are recomputed with LeRobot's own functions.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from envs.errors import GpaynError
from gpayn_data import features as F
from gpayn_data.migrate import _list_column

COLUMNS = {F.STATE: (0, len(F.STATE_NAMES)), F.ENV_STATE: (len(F.STATE_NAMES), len(F.RECORD_LAYOUT))}
"""Format-3 column -> its slice of the record."""
NEXT = {F.NEXT_STATE: F.STATE, F.NEXT_ENV_STATE: F.ENV_STATE}


def replay_records(root: Path, on_episode: Callable[[int], None] | None = None) -> dict[int, np.ndarray]:
    """Episode index -> (T + 1, 45) records: the state before each stored action and the one after the last."""
    from gpayn_data.enrich_frames import EnvCache
    from gpayn_data.metadata import episodes
    from gpayn_data.render import load_episode, replay

    table = episodes(root=root, check_format=False)
    cache = EnvCache()
    out: dict[int, np.ndarray] = {}
    try:
        for k in range(len(table)):
            ep = load_episode(root, k, table)
            rows: list[np.ndarray] = []

            def keep(_env: object, _t: int, info: dict, rows: list[np.ndarray] = rows) -> None:
                rows.append(info["record"])

            replay(ep, keep, env=cache.get(ep))
            out[int(table["episode_index"].iloc[k])] = np.stack(rows).astype(np.float32)
            if on_episode is not None:
                on_episode(k)
    finally:
        cache.close()
    return out


def _frame_values(table: pa.Table, records: dict[int, np.ndarray]) -> dict[str, np.ndarray]:
    """The four format-3 columns of the rows of ``table``, from the replayed records."""
    ep = table.column("episode_index").to_numpy()
    fi = table.column("frame_index").to_numpy()
    now = np.stack([records[int(e)][int(f)] for e, f in zip(ep, fi, strict=True)])
    nxt = np.stack([records[int(e)][int(f) + 1] for e, f in zip(ep, fi, strict=True)])
    out = {key: now[:, a:b] for key, (a, b) in COLUMNS.items()}
    out.update({key: nxt[:, slice(*COLUMNS[base])] for key, base in NEXT.items()})
    return out


def _rewrite_data(path: Path, records: dict[int, np.ndarray]) -> None:
    table = pq.read_table(path)
    values = _frame_values(table, records)
    cols = {name: (_list_column(values[name]) if name in values else table.column(name))
            for name in table.column_names}
    pq.write_table(pa.table(cols), path, compression="snappy")


def _episode_stats(records: dict[int, np.ndarray]) -> dict[int, dict[str, dict[str, np.ndarray]]]:
    from lerobot.datasets.compute_stats import get_feature_stats

    out = {}
    for e, rec in records.items():
        cols = {key: rec[:-1, a:b] for key, (a, b) in COLUMNS.items()}
        cols.update({key: rec[1:, slice(*COLUMNS[base])] for key, base in NEXT.items()})
        out[e] = {key: get_feature_stats(v, axis=0, keepdims=False) for key, v in cols.items()}
    return out


def _rewrite_episodes(path: Path, stats: dict[int, dict[str, dict[str, np.ndarray]]]) -> None:
    eps = pq.read_table(path).to_pandas()
    out = {c: list(eps[c]) for c in eps.columns}
    for key in (*COLUMNS, *NEXT):
        names = {stat for e in stats.values() for stat in e[key]}
        for stat in sorted(names):
            out[f"stats/{key}/{stat}"] = [stats[int(e)][key][stat].tolist() for e in eps["episode_index"]]
    out = {k: [v.tolist() if isinstance(v, np.ndarray) else v for v in vals] for k, vals in out.items()}
    pq.write_table(pa.Table.from_pydict(out), path, compression="snappy")


def _rewrite_info_and_stats(root: Path, stats: dict[int, dict[str, dict[str, np.ndarray]]]) -> None:
    from lerobot.datasets.compute_stats import aggregate_feature_stats

    info_path, stats_path = root / "meta/info.json", root / "meta/stats.json"
    info = json.loads(info_path.read_text())
    canonical = F.dataset_features(images=False, clip=False)
    for key in (*COLUMNS, *NEXT):
        info["features"][key] = {**canonical[key], "shape": list(canonical[key]["shape"])}
    info_path.write_text(json.dumps(info, indent=4))
    if stats_path.is_file():
        glob = json.loads(stats_path.read_text())
        for key in (*COLUMNS, *NEXT):
            agg = aggregate_feature_stats([s[key] for s in stats.values()])
            glob[key] = {k: np.asarray(v).tolist() for k, v in agg.items()}
        stats_path.write_text(json.dumps(glob, indent=4))


def upgrade_to_v3(root: Path, on_episode: Callable[[int], None] | None = None) -> int:
    """Rewrite the format-2 dataset at ``root`` (a copy: the caller keeps the source) as format 3; returns the
    number of episodes replayed."""
    info = json.loads((root / "meta/info.json").read_text())
    state = info["features"].get(F.STATE, {}).get("names")
    env = info["features"].get(F.ENV_STATE, {}).get("names")
    if state != F.LEGACY_STATE_NAMES or env != F.LEGACY_ENV_STATE_NAMES:
        raise GpaynError(f"{root}: {F.STATE} / {F.ENV_STATE} names are not format 2's; cannot migrate it")
    records = replay_records(root, on_episode)
    for path in sorted((root / "data").glob("chunk-*/file-*.parquet")):
        _rewrite_data(path, records)
    stats = _episode_stats(records)
    for path in sorted((root / "meta/episodes").glob("chunk-*/file-*.parquet")):
        _rewrite_episodes(path, stats)
    _rewrite_info_and_stats(root, stats)
    return len(records)

