"""Delete or split episodes with LeRobot's own dataset tools, keeping gpayn's per-episode metadata:
``python -m gpayn_data.edit REPO --delete 3,5 --out DIR`` or ``--split train=0.8,val=0.2 --out DIR``.

LeRobot's ``delete_episodes`` / ``split_dataset`` (``lerobot-edit-dataset``) rebuild ``meta/episodes`` from the
columns they know, so the ``gpayn/*`` columns (object, generator, success, seed, grasp pose ...) are dropped and
``gpayn_data.episodes()`` refuses the result. This runs the same tools and then writes those columns back, re-indexed,
plus the collection record with where the episodes came from. An edited dataset cannot be resumed with ``collect``
(its episode seeds no longer follow the collection's order); everything else (train, render, enrich) reads it.
"""

from __future__ import annotations

import argparse
import re
import shutil
import sys
from pathlib import Path

from envs.errors import GpaynError, cli_main
from gpayn_data import faults
from gpayn_data.metadata import EPISODE_PREFIX, default_root, episodes, read_collection, write_collection


def restore_episode_columns(src_root: Path, dst_root: Path, kept: list[int], table=None) -> None:  # noqa: ANN001
    """Give the dataset at ``dst_root`` (episode ``i`` = source episode ``kept[i]``) the source's ``gpayn/*``
    columns and collection record; ``table`` is the source's ``episodes()`` table when the caller has it."""
    import pandas as pd

    table = (episodes(root=src_root) if table is None else table).set_index("episode_index")
    for path in sorted((dst_root / "meta" / "episodes").rglob("*.parquet")):
        df = pd.read_parquet(path)
        for col in table.columns:
            df[EPISODE_PREFIX + col] = [table.at[kept[int(i)], col] for i in df["episode_index"]]
        df.to_parquet(path, index=False)
    collection = dict(read_collection(src_root) or {})
    collection["derived_from"] = {"root": str(Path(src_root).resolve()), "episodes": kept}
    write_collection(dst_root, collection)


def _parse_indices(text: str, total: int) -> list[int]:
    """``"3,5,10-12"`` -> [3, 5, 10, 11, 12], each in [0, total)."""
    out: list[int] = []
    for part in filter(None, text.split(",")):
        lo, _, hi = part.partition("-")
        if not (lo.isdigit() and (not hi or hi.isdigit())):
            raise GpaynError(f"bad episode list {text!r}: expected e.g. 3,5,10-12")
        out += range(int(lo), int(hi or lo) + 1)
    bad = sorted(i for i in out if i >= total)
    if bad or not out:
        raise GpaynError(f"bad episode list {text!r}: the dataset has episodes 0..{total - 1}")
    return sorted(set(out))


def _parse_splits(text: str, total: int) -> dict[str, list[int]]:
    """``"train=0.8,val=0.2"`` (fractions, in episode order) or ``"train=0-29,val=30-39"`` -> name: episodes."""
    splits: dict[str, list[int]] = {}
    start = 0
    for part in re.split(r",(?=[A-Za-z_][\w-]*=)", text):
        name, sep, value = part.partition("=")
        if not (sep and name and value):
            raise GpaynError(f"bad --split {text!r}: expected e.g. train=0.8,val=0.2 or train=0-29,val=30-39")
        if "." in value:  # a fraction of the episodes, taken in order
            n = round(float(value) * total) if value.replace(".", "", 1).isdigit() else -1
            if n < 0:
                raise GpaynError(f"bad --split {text!r}: {value!r} is not a fraction")
            splits[name], start = list(range(start, min(start + n, total))), start + n
        else:
            splits[name] = _parse_indices(value, total)
    if not all(splits.values()):
        raise GpaynError(f"bad --split {text!r}: every split needs at least one of the {total} episodes")
    return splits


@cli_main(usage=(OSError, ValueError))
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gpayn_data.edit", description=__doc__.splitlines()[0])
    ap.add_argument("repo_id", help="source dataset repo id, e.g. local/icub_sugar")
    ap.add_argument("--root", type=Path, default=None, help="source dataset directory (default datasets/<repo_id>)")
    what = ap.add_mutually_exclusive_group(required=True)
    what.add_argument("--delete", metavar="EPISODES", help="episodes to leave out, e.g. 3,5,10-12")
    what.add_argument("--split", metavar="SPLITS",
                      help="name=fraction pairs, in episode order (train=0.8,val=0.2), or name=episodes "
                           "(train=0-29,val=30-39)")
    ap.add_argument("--out", type=Path, required=True,
                    help="new dataset directory (--split: one sub-folder per split); must not exist")
    ap.add_argument("--out-repo", default=None, help="repo id of the new dataset (default <repo_id>_edited)")
    a = ap.parse_args(argv)
    root = a.root or default_root(a.repo_id)
    if not (root / "meta" / "info.json").is_file():
        raise GpaynError(f"no dataset at {root} (give --root)")
    from gpayn_data.integrity import require_intact

    require_intact(root)  # before LeRobot opens it (it would try to download a file it cannot read)
    if a.out.exists():
        raise GpaynError(f"{a.out} already exists; choose a new --out (nothing was changed)")
    table = episodes(root=root)
    total = len(table)
    if a.delete:  # every check before LeRobot loads anything
        dropped = _parse_indices(a.delete, total)
        splits = {"": [i for i in range(total) if i not in dropped]}
        if not splits[""]:
            raise GpaynError("--delete would leave no episodes")
    else:
        splits = _parse_splits(a.split, total)
    from lerobot.datasets import dataset_tools
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    src = LeRobotDataset(a.repo_id, root=root, video_backend="pyav")
    # Written beside --out and renamed into place when complete: a full disk or a kill never leaves half a dataset
    # at --out (the same command then starts over; a temporary folder a kill left is ours to remove).
    tmp = a.out.parent / f".{a.out.name}.editing"
    if tmp.exists():
        shutil.rmtree(tmp)
    try:
        with faults.write_site("edit", tmp):
            if a.delete:
                dataset_tools.delete_episodes(src, dropped, output_dir=tmp,
                                              repo_id=a.out_repo or f"{a.repo_id}_edited")
            else:
                dataset_tools.split_dataset(src, splits, output_dir=tmp)
        for name, kept in splits.items():
            with faults.write_site("edit", tmp / name):
                restore_episode_columns(root, tmp / name, sorted(kept), table)
        tmp.replace(a.out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)  # frees what this run took; nothing else was changed
        raise
    for name, kept in splits.items():
        print(f"wrote {a.out / name}: {len(kept)} of {total} episodes")
    return 0

if __name__ == "__main__":
    sys.exit(main())
