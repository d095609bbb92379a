"""``python -m gpayn_data.collect --repo REPO_ID``: record scripted demonstrations into a LeRobot v3.0 dataset.

Episode k (counted over the whole dataset) uses seed ``seed + k`` and object ``objects[k % len(objects)]``, so a
collection is reproducible and the same whether it ran in one go, was resumed, or was split over workers (each
worker takes a contiguous block of episodes into its own shard dataset; the shards are merged in order with
LeRobot's aggregation). ``--episodes`` is the target total: a resumed run collects what is missing.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

from envs.errors import GpaynError, cli_main
from gpayn_data.collect_config import CollectConfig
from gpayn_data.parallel import WorkerError

log = logging.getLogger("gpayn_data.collect")

def parse_args(argv: list[str] | None) -> CollectConfig:
    ap = argparse.ArgumentParser(prog="python -m gpayn_data.collect", description=__doc__.splitlines()[0])
    ap.add_argument("--repo", required=True, help="dataset repo id, e.g. local/icub_sugar")
    ap.add_argument("--root", type=Path, default=None, help="dataset directory (default datasets/<repo>)")
    ap.add_argument("--object", default="004_sugar_box",
                    help="object name(s), comma separated: a proxy (004_sugar_box, ...), a real mesh "
                         "(004_sugar_box_mesh, ...) or a mesh file (OBJ/GLB/GLTF/STL/PLY, metres; needs --object-mass)")
    ap.add_argument("--object-mass", type=float, default=None, help="mass [kg] of the mesh-file objects")
    ap.add_argument("--generator", default="superquadric", help="grasp generator (superquadric, vgn, true_pose)")
    ap.add_argument("--episodes", type=int, default=20, help="target number of episodes (default 20)")
    ap.add_argument("--seed", type=int, default=0,
                    help="seed of the first episode; episode k uses seed + k (default 0)")
    ap.add_argument("--workers", type=int, default=1, help="parallel env processes")
    ap.add_argument("--images", action="store_true", help="store head-camera video")
    ap.add_argument("--clip", action="store_true", help="store CLIP embeddings of the head camera")
    ap.add_argument("--resume", action="store_true", help="append to an existing dataset")
    ap.add_argument("--repair", action="store_true",
                    help="with --resume, repair a damaged dataset: keep its intact episodes, drop the rest (the run "
                         "records them again); without it a damaged dataset is refused with what would be dropped")
    ap.add_argument("--checkpoint-every", type=int, default=20, help="episodes between finalizations")
    ap.add_argument("--max-episode-steps", type=int, default=2000,
                    help="episode cap (paper 2000); lower caps truncate the demos, e.g. for tiny test datasets")
    ap.add_argument("-v", "--verbose", action="store_true", help="log every episode and the LeRobot writer's messages")
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO if a.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    return CollectConfig(repo_id=a.repo, root=a.root, objects=[o for o in a.object.split(",") if o],
                         object_mass=a.object_mass,
                         generator=a.generator, episodes=a.episodes, seed=a.seed, workers=a.workers,
                         images=a.images, clip=a.clip, resume=a.resume, repair=a.repair,
                         checkpoint_every=a.checkpoint_every, max_episode_steps=a.max_episode_steps)


def prepare(cfg: CollectConfig) -> tuple[bool, list[dict], dict | None]:
    """Decide create vs resume; returns (create, existing episode rows, existing collection record)."""
    from gpayn_data.parallel import restore_before_merge
    from gpayn_data.spool import existing_collection, open_for_append

    root = cfg.root
    assert root is not None
    restore_before_merge(root)
    collection = existing_collection(root, resume=cfg.resume, run="run", choose="--root/--repo")
    if collection is None:
        return True, [], None
    if "derived_from" in collection:
        raise GpaynError(f"{root} was made by gpayn_data.edit from {collection['derived_from']['root']}; its episodes "
                         "no longer follow the collection's seeds, so collect into a new dataset instead")
    interrupted = collection["runs"] and collection["runs"][-1]["status"] != "complete"
    same = collection["config"] == cfg.dataset_config()
    if not cfg.resume and not (interrupted and same):
        raise GpaynError(f"dataset already exists at {root}; pass --resume to append to it (nothing was changed)")
    if not same:
        raise GpaynError(f"cannot resume {root}: it was collected with {collection['config']}, "
                         f"this run asks for {cfg.dataset_config()}")
    rows = open_for_append(root, repair=cfg.repair)
    return rows is None, rows or [], collection


def run(cfg: CollectConfig) -> int:
    from gpayn_data import features as F
    from gpayn_data.metadata import finish_run, start_run, write_collection
    from gpayn_data.progress import Progress, summary_table

    create, rows, collection = prepare(cfg)
    if cfg.clip:  # which CLIP makes the features: recorded, and never mixed with another's on --resume
        from envs.perception.clip_flare import clip_identity
        from gpayn_data.metadata import claim_clip, new_collection

        collection = claim_clip(collection or new_collection(cfg.dataset_config()), clip_identity(), cfg.root)
    done = len(rows)
    if done >= cfg.episodes and not _shards_dir(cfg).exists():
        print(f"{cfg.root}: already has {done} episodes (target {cfg.episodes}); nothing to do")
        return 0
    feats = F.dataset_features(images=cfg.images, clip=cfg.clip)
    progress = Progress(total=cfg.episodes, initial=done, initial_success=sum(bool(r["success"]) for r in rows))
    status = "interrupted"
    t0 = time.perf_counter()
    try:
        if cfg.workers == 1 and not _shards_dir(cfg).exists():
            rows = _collect_sequential(cfg, feats, create, rows, collection, progress)
        else:
            rows = _collect_parallel(cfg, feats, create, rows, collection, progress)
        status = "complete"
    except KeyboardInterrupt:
        progress.close()
        from gpayn_data.metadata import episodes

        kept = len(episodes(root=cfg.root)) if (cfg.root / "meta/info.json").exists() else 0
        print(f"interrupted: {kept} finished episodes are saved in {cfg.root}; run the same command with --resume "
              "to continue", file=sys.stderr)
        return 130
    finally:
        progress.close()  # before any error line: it gets a line of its own
        if (cfg.root / "meta/info.json").exists():
            from gpayn_data.metadata import episodes, read_collection

            coll = read_collection(cfg.root) or start_run(None, cfg.dataset_config(), 0)
            finish_run(coll, status, len(episodes(root=cfg.root)))
            write_collection(cfg.root, coll)
    progress.close()
    elapsed = time.perf_counter() - t0
    new_frames = sum(r["length"] for r in rows[done:])
    summary_table(rows, cfg.root, elapsed, new_frames)
    return 0


def _collect_sequential(cfg, feats, create, rows, collection, progress):  # noqa: ANN001, ANN202
    from gpayn_data.metadata import start_run, write_collection
    from gpayn_data.writer import EpisodeWriter, record_into

    writer = EpisodeWriter(cfg.repo_id, cfg.root, feats, create=create, checkpoint_every=cfg.checkpoint_every,
                           rows=rows)
    write_collection(cfg.root, start_run(collection, cfg.dataset_config(), writer.num_episodes))
    record_into(writer, cfg, range(writer.num_episodes, cfg.episodes), progress.update)
    return writer.rows


def _shards_dir(cfg: CollectConfig) -> Path:
    assert cfg.root is not None
    return cfg.root.parent / f".{cfg.root.name}.shards"


def _collect_parallel(cfg, feats, create, rows, collection, progress):  # noqa: ANN001, ANN202
    from gpayn_data.parallel import collect_in_shards

    return collect_in_shards(cfg, feats, create, rows, collection, progress, _shards_dir(cfg))


@cli_main(failures=(WorkerError,))
def main(argv: list[str] | None = None) -> int:
    import datasets

    datasets.disable_progress_bars()  # per-episode "Map" bars would drown the collection progress bar
    return run(parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
