"""Parallel collection: N env processes, each writing a contiguous block of episodes into its own shard dataset,
merged in order into the target dataset with LeRobot's ``aggregate_datasets``.

The shard plan (blocks of global episode indices) is saved in the shards folder, so an interrupted parallel run is
resumed shard by shard and merged only when every shard is complete.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import logging
import multiprocessing as mp
import os
import queue
import shutil
from pathlib import Path

from envs.errors import GpaynError, disk_full

log = logging.getLogger(__name__)

PLAN_FILE = "plan.json"


class WorkerError(GpaynError):
    """A collection worker process died or failed (exit 1: not the user's input)."""


def _worker(index: int, cfg_dict: dict, shard_root: str, start: int, end: int, feats: dict, q: mp.Queue) -> None:
    """Record one shard; an error goes to the collecting process as one line (``("error", index, text, file)``,
    ``file`` naming what a full disk stopped, else None), exit 1."""
    try:
        _record_shard(cfg_dict, Path(shard_root), start, end, feats, q)
    except Exception as exc:  # noqa: BLE001 - any failure of the worker is reported by the collecting process
        full = disk_full(exc)  # a full disk is reported as one, naming the file (``envs.errors.cli_main``)
        q.put(("error", index, " ".join(f"{type(exc).__name__}: {exc}".split()),
               os.fsdecode(full.filename or shard_root) if full else None))
        raise SystemExit(1) from None


def _record_shard(cfg_dict: dict, root: Path, start: int, end: int, feats: dict, q: mp.Queue) -> None:
    from gpayn_data.collect_config import CollectConfig
    from gpayn_data.spool import open_for_append
    from gpayn_data.writer import EpisodeWriter, Interrupted, record_into

    cfg = CollectConfig(**cfg_dict)
    parent = os.getppid()

    def report(row: dict) -> None:
        q.put(("row", row))
        if os.getppid() != parent:  # the collecting process died (e.g. SIGKILL): finalize and stop
            raise Interrupted("the collecting process is gone")

    # one writer per shard at a time: a worker orphaned by a killed run finishes its episode before a resumed one
    with (root.parent / f"{root.name}.lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        rows = open_for_append(root, repair=cfg.repair)
        writer = EpisodeWriter(f"local/{root.name}", root, feats, create=rows is None,
                               checkpoint_every=cfg.checkpoint_every, rows=rows)
        for row in writer.rows[len(writer.rows) - writer.recovered:]:
            q.put(("row", row))  # recovered from the spool: done
        with contextlib.suppress(Interrupted):
            record_into(writer, cfg, range(start + writer.num_episodes, end), report)


def _plan(done: int, target: int, workers: int) -> list[tuple[int, int]]:
    n = target - done
    sizes = [n // workers + (1 if i < n % workers else 0) for i in range(workers)]
    blocks, start = [], done
    for s in sizes:
        if s:
            blocks.append((start, start + s))
            start += s
    return blocks


def collect_in_shards(cfg, feats: dict, create: bool, rows: list[dict], collection, progress,  # noqa: ANN001
                      shards: Path) -> list[dict]:
    from gpayn_data.metadata import episodes, start_run, write_collection, write_json

    plan_path = shards / PLAN_FILE
    if plan_path.is_file():
        plan = json.loads(plan_path.read_text())
        merged = plan["base_episodes"] + sum(e - s for s, e in plan["blocks"])
        if len(rows) == merged > plan["base_episodes"] and plan["config"] == cfg.dataset_config():
            log.warning("%s: the shards were merged before the run stopped; removing %s", cfg.root, shards)
            shutil.rmtree(shards)  # killed between the merge's rename and its clean-up: nothing left to do
            return rows
        if plan["base_episodes"] != len(rows) or plan["config"] != cfg.dataset_config():
            raise GpaynError(f"unfinished parallel run in {shards} does not match this dataset/config; "
                             "remove that folder to start over")
        blocks = [tuple(b) for b in plan["blocks"]]
    else:
        blocks = _plan(len(rows), cfg.episodes, cfg.workers)
        shards.mkdir(parents=True, exist_ok=True)
        write_json(plan_path, {"base_episodes": len(rows), "blocks": blocks, "config": cfg.dataset_config()})
    shard_roots = [shards / f"shard-{i:03d}" for i in range(len(blocks))]
    cfg_dict = {k: getattr(cfg, k) for k in ("repo_id", "root", "objects", "generator", "episodes", "seed",
                                             "workers", "images", "clip", "resume", "repair", "checkpoint_every",
                                             "max_episode_steps")}
    ctx = mp.get_context("spawn")
    q: mp.Queue = ctx.Queue()
    procs = [ctx.Process(target=_worker, args=(i, cfg_dict, str(r), s, e, feats, q), daemon=False)
             for i, (r, (s, e)) in enumerate(zip(shard_roots, blocks, strict=True))]
    for p in procs:
        p.start()
    errors: dict[int, str] = {}
    full: dict[int, str] = {}  # worker -> the file it could not write: the disk is full
    try:
        while any(p.is_alive() for p in procs) or not q.empty():
            with contextlib.suppress(queue.Empty):
                kind, *payload = q.get(timeout=0.5)
                if kind == "row":
                    progress.update(payload[0])
                else:
                    errors[payload[0]] = payload[1]
                    if payload[2]:
                        full[payload[0]] = payload[2]
    except KeyboardInterrupt:
        for p in procs:
            p.join(timeout=60)
        raise
    for p in procs:
        p.join()
    for name in full.values():
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), name)
    _check_workers(procs, errors, shard_roots, [e - s for s, e in blocks], shards)
    return _merge(cfg, create, rows, collection, shard_roots, shards, start_run, write_collection, episodes)


def _check_workers(procs: list, errors: dict[int, str], shard_roots: list[Path], wanted: list[int],
                   shards: Path) -> None:
    """Raise ``WorkerError`` naming the first worker that failed, was killed or stopped short, with its own error.

    The collecting process was not interrupted (that raises ``KeyboardInterrupt`` before), so a worker that stopped
    early got a signal of its own (e.g. ``kill`` of its pid): a failure of the run, exit 1, not an interruption.
    """
    from gpayn_data.metadata import episodes

    for i, (p, root, n) in enumerate(zip(procs, shard_roots, wanted, strict=True)):
        if i in errors:
            how = f"failed: {errors[i]}"
        elif p.exitcode and p.exitcode < 0:
            how = f"was killed by signal {-p.exitcode}"  # its shard may be unfinalized: not read here
        elif p.exitcode:
            how = f"failed with exit code {p.exitcode}"
        elif (done := len(episodes(root=root)) if (root / "meta/info.json").is_file() else 0) != n:
            how = f"stopped after {done} of its {n} episodes (it was sent SIGINT/SIGTERM)"
        else:
            continue
        raise WorkerError(f"collection worker {i} ({root.name}) {how}; its finished episodes are kept in {shards}: "
                          "run the same command with --resume to finish")


def restore_before_merge(root: Path) -> None:
    """Undo half a merge a kill left (``root`` moved aside, the merged copy not yet in its place): ``root`` is put
    back and the shards are merged again. Called before anything reads ``root``."""
    old = root.parent / f".{root.name}.old"
    if old.is_dir():
        if root.exists():
            shutil.rmtree(old)  # the merged dataset is in place: the old one is no longer needed
        else:
            log.warning("restoring %s from %s (a merge was cut short)", root, old)
            old.replace(root)


def _merge(cfg, create, rows, collection, shard_roots, shards, start_run, write_collection,  # noqa: ANN001, ANN202
           episodes):
    from lerobot.datasets.aggregate import aggregate_datasets

    root: Path = cfg.root
    sources = ([] if create else [root]) + shard_roots
    tmp = root.parent / f".{root.name}.merging"
    if tmp.exists():
        shutil.rmtree(tmp)
    aggregate_datasets(repo_ids=[cfg.repo_id] * len(sources), aggr_repo_id=cfg.repo_id, roots=sources,
                       aggr_root=tmp)
    merged = list(rows)
    for r in shard_roots:
        for row in episodes(root=r).to_dict("records"):
            merged.append({**row, "episode_index": len(merged)})
    write_collection(tmp, start_run(collection, cfg.dataset_config(), len(rows)))
    old = root.parent / f".{root.name}.old"
    if root.exists():
        root.replace(old)
    tmp.replace(root)
    if old.exists():
        shutil.rmtree(old)
    shutil.rmtree(shards)
    return merged
