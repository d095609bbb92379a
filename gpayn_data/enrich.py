"""``python -m gpayn_data.enrich REPO --images --clip --out-repo NAME``: add head-camera video and/or CLIP features
to a recorded dataset, by exact replay, into a NEW dataset.

A dataset stores each episode's seed and actions and the simulation is deterministic, so images and CLIP features
can be made after the fact instead of inside the collection loop: every episode is replayed (``render.replay``,
each state checked against the stored ``observation.state``), only the head camera is rendered, at the resolution
``collect --images`` stores (CLIP sees that same image), and CLIP runs in batches on ``--device``. The output has
every column of the source unchanged, the same per-episode metadata and the collection config of a dataset
collected with these options (so ``collect --resume`` can extend it); the enrich run, its source and the CLIP weights
are recorded in ``meta/gpayn_collection.json``. The source is only read; an existing output is refused unless
``--resume``. Writing goes through ``collect``'s crash-safe writer, so a kill loses at most the episode in flight.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from envs.errors import GpaynError, cli_main
from gpayn_data import features as F
from gpayn_data.collect_config import REPO_ID_RE
from gpayn_data.parallel import WorkerError
from gpayn_data.render import ReplayDivergence

LEROBOT_COLUMNS = ("timestamp", "frame_index", "episode_index", "index", "task_index")
"""Columns LeRobot fills itself on ``add_frame``/``save_episode`` (not copied, recomputed identically)."""


@dataclass
class EnrichConfig:
    repo_id: str
    """Source dataset repo id."""
    out_repo_id: str
    """Repo id of the new dataset."""
    root: Path | None = None
    """Source dataset directory (default ``datasets/<repo_id>``)."""
    out_root: Path | None = None
    """Output dataset directory (default ``datasets/<out_repo_id>``)."""
    images: bool = False
    """Add ``observation.images.head`` (480x640 head camera, AV1 video as ``collect --images``)."""
    clip: bool = False
    """Add ``observation.clip`` (512-d CLIP ViT-B/32 embedding of the head camera per frame)."""
    workers: int = 1
    """Render processes (1: render in this process; N > 1: N processes render ahead while this one encodes)."""
    device: str = "cpu"
    """Where CLIP runs: ``cpu`` or ``cuda``."""
    batch_size: int = 32
    """Images per CLIP forward pass."""
    resume: bool = False
    repair: bool = False
    """On ``resume``, repair a damaged output (keep its intact episodes, render the rest again), as ``collect``."""
    checkpoint_every: int = 20
    """Episodes between finalizations of the output (as ``collect``)."""
    clip_weights: str | None = None
    """CLIP weights file (default ``$GPAYN_CLIP_WEIGHTS``, else open_clip's "openai" download, else random)."""
    push: str | None = None
    """Local-hub repo id the finished output is pushed to as a new revision (``--push``), or None."""
    hub: str | None = None
    """Hub directory for ``push`` (default ``$GPAYN_HUB`` or ``~/.cache/gpayn/hub``)."""

    def __post_init__(self) -> None:
        from gpayn_data.hub import validate_repo_id
        from gpayn_data.metadata import default_root

        if self.push is not None:
            validate_repo_id(self.push)  # before hours of rendering, not after

        for name, repo in (("source", self.repo_id), ("--out-repo", self.out_repo_id)):
            if not REPO_ID_RE.match(repo):
                raise GpaynError(f"bad {name} repo id {repo!r}: expected 'namespace/name' (letters, digits, . _ -)")
        if not (self.images or self.clip):
            raise GpaynError("nothing to add: pass --images and/or --clip")
        for flag, value in (("--workers", self.workers), ("--batch-size", self.batch_size),
                            ("--checkpoint-every", self.checkpoint_every)):
            if value < 1:
                raise GpaynError(f"{flag} must be >= 1, got {value}")
        if self.device not in ("cpu", "cuda"):
            raise GpaynError(f"--device must be cpu or cuda, got {self.device!r}")
        if self.device == "cuda" and self.clip:
            import torch

            if not torch.cuda.is_available():
                raise GpaynError("--device cuda: no CUDA device is available here (use --device cpu)")
        self.root = Path(self.root) if self.root is not None else default_root(self.repo_id)
        self.out_root = Path(self.out_root) if self.out_root is not None else default_root(self.out_repo_id)
        if self.out_root.resolve() == self.root.resolve():
            raise GpaynError(f"the output {self.out_root} is the source dataset: enrich never modifies a dataset in "
                             "place; choose another --out-repo/--out-root")

    def added(self) -> dict[str, bool]:
        return {"images": self.images, "clip": self.clip}


class Source:
    """The dataset being enriched, read only: its features, tasks, episode table and collection record."""

    def __init__(self, repo_id: str, root: Path) -> None:
        import pandas as pd

        from gpayn_data.metadata import episodes, read_collection

        self.repo_id, self.root = repo_id, Path(root)
        info_path = self.root / "meta/info.json"
        if not info_path.is_file():
            raise GpaynError(f"no dataset at {self.root} (meta/info.json missing)")
        from gpayn_data.integrity import require_intact

        require_intact(self.root)
        self.collection = read_collection(self.root)
        if self.collection is None:
            raise GpaynError(f"{self.root} is not a gpayn dataset (no meta/gpayn_collection.json): enrich needs its "
                             "episode seeds and collection config to replay it")
        info = json.loads(info_path.read_text())
        self.features = {k: {**v, "shape": tuple(v["shape"])} for k, v in info["features"].items()
                         if k not in LEROBOT_COLUMNS}
        stored = [k for k, v in self.features.items() if v["dtype"] in ("video", "image")]
        if stored:
            raise GpaynError(f"{self.root} already stores images ({', '.join(stored)}); enrich adds to datasets "
                             "without them (enrich their state-only source instead)")
        missing = [k for k in (F.STATE, F.ACTION, F.REWARD) if k not in self.features]
        if missing:
            raise GpaynError(f"{self.root} lacks {missing}: not a gpayn demonstration dataset")
        self.table = episodes(root=self.root)
        if not len(self.table):
            raise GpaynError(f"{self.root} has no episodes")
        tasks = pd.read_parquet(self.root / "meta/tasks.parquet")
        self.tasks = {int(i): str(task) for task, i in zip(tasks.index, tasks["task_index"], strict=True)}

    @property
    def num_episodes(self) -> int:
        return len(self.table)

    def frames(self, k: int) -> list[dict]:
        """Episode ``k``'s frames as ``add_frame`` takes them: every stored feature with its dtype and shape, and
        the task text (LeRobot's own columns are recomputed on write, to the same values)."""
        import numpy as np
        import pyarrow as pa

        from gpayn_data.render import read_episode_frames

        table = read_episode_frames(self.root, k)
        n = table.num_rows
        columns: dict[str, list | np.ndarray] = {}
        for key, feat in self.features.items():
            col = table[key].combine_chunks()
            if feat["dtype"] == "string":
                columns[key] = col.to_pylist()
                continue
            flat = col.flatten() if pa.types.is_fixed_size_list(col.type) or pa.types.is_list(col.type) else col
            columns[key] = np.asarray(flat.to_numpy(zero_copy_only=False), dtype=feat["dtype"]).reshape(
                n, *feat["shape"])
        tasks = [self.tasks[i] for i in table["task_index"].to_pylist()]
        return [{**{key: v[t] for key, v in columns.items()}, "task": tasks[t]} for t in range(n)]

    def row(self, k: int) -> dict:
        row = self.table.iloc[k].to_dict()
        row.pop("episode_index", None)
        return row

    def output_features(self, added: dict[str, bool]) -> dict[str, dict]:
        """The source's features plus the added ones, in the order ``collect`` writes them."""
        canonical = F.dataset_features(images=added["images"], clip=added["clip"] or F.CLIP in self.features)
        new = {F.IMAGE: added["images"], F.CLIP: added["clip"]}
        out = {k: self.features.get(k, v) for k, v in canonical.items() if k in self.features or new.get(k)}
        return {**out, **{k: v for k, v in self.features.items() if k not in out}}


def parse_args(argv: list[str] | None) -> EnrichConfig:
    ap = argparse.ArgumentParser(prog="python -m gpayn_data.enrich", description=__doc__.splitlines()[0])
    ap.add_argument("repo", help="source dataset repo id, e.g. local/icub_sugar (only read)")
    ap.add_argument("--root", type=Path, default=None, help="source dataset directory (default datasets/<repo>)")
    ap.add_argument("--images", action="store_true",
                    help="add observation.images.head: the 480x640 head camera as AV1 video, as collect --images")
    ap.add_argument("--clip", action="store_true",
                    help="add observation.clip: the 512-d CLIP ViT-B/32 embedding of the head camera per frame, as "
                         "collect --clip")
    ap.add_argument("--out-repo", required=True, help="repo id of the new dataset, e.g. local/icub_sugar_vision")
    ap.add_argument("--out-root", type=Path, default=None, help="output directory (default datasets/<out-repo>)")
    ap.add_argument("--workers", type=int, default=1,
                    help="render processes (default 1: in this process; N > 1: N processes render the next episodes "
                         "while this one runs CLIP and writes)")
    ap.add_argument("--device", default="cpu", help="device for CLIP: cpu (default) or cuda")
    ap.add_argument("--batch-size", type=int, default=32, help="images per CLIP forward pass (default 32)")
    ap.add_argument("--resume", action="store_true",
                    help="continue an interrupted (or extend an earlier) enrich into the existing output")
    ap.add_argument("--repair", action="store_true",
                    help="with --resume, repair a damaged output: keep its intact episodes, render the rest again")
    ap.add_argument("--checkpoint-every", type=int, default=20,
                    help="episodes between finalizations of the output (default 20)")
    ap.add_argument("--clip-weights", default=None,
                    help="CLIP weights file (default $GPAYN_CLIP_WEIGHTS, else open_clip's 'openai' download, else a "
                         "random init of the same architecture, with a warning)")
    ap.add_argument("--push", default=None, metavar="REPO_ID",
                    help="when finished, push the output to the local hub as a new revision of REPO_ID")
    ap.add_argument("--hub", default=None, help="hub directory for --push (default $GPAYN_HUB or ~/.cache/gpayn/hub)")
    ap.add_argument("-v", "--verbose", action="store_true", help="log every episode and the LeRobot writer's messages")
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO if a.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    return EnrichConfig(repo_id=a.repo, out_repo_id=a.out_repo, root=a.root, out_root=a.out_root, images=a.images,
                        clip=a.clip, workers=a.workers, device=a.device, batch_size=a.batch_size, resume=a.resume,
                        repair=a.repair, checkpoint_every=a.checkpoint_every, clip_weights=a.clip_weights, push=a.push,
                        hub=a.hub)


def _out_config(src: Source, cfg: EnrichConfig) -> dict:
    """The collection config a ``collect`` with the added options would have recorded."""
    config = dict(src.collection["config"])
    for key, on in cfg.added().items():
        config[key] = bool(config.get(key)) or on
    return config


def _last_enrich(collection: dict) -> dict | None:
    return next((r["enrich"] for r in reversed(collection["runs"]) if "enrich" in r), None)


def prepare(cfg: EnrichConfig, src: Source) -> tuple[bool, list[dict], dict]:
    """Create vs resume the output; returns (create, its finished episode rows, its collection record)."""
    from gpayn_data.spool import existing_collection, open_for_append

    out = cfg.out_root
    assert out is not None
    if cfg.clip and F.CLIP in src.features:
        raise GpaynError(f"{src.root} already stores observation.clip; drop --clip (--images alone keeps its features)")
    fresh = {"format_version": src.collection.get("format_version", 1), "config": _out_config(src, cfg),
             "runs": [dict(r) for r in src.collection["runs"]]}
    if "clip" in src.collection:  # the source's CLIP features are carried over, and so is which CLIP made them
        fresh["clip"] = src.collection["clip"]
    collection = existing_collection(out, resume=cfg.resume, run="enrich", choose="--out-repo/--out-root")
    if collection is None:
        return True, [], fresh
    if not cfg.resume:
        raise GpaynError(f"dataset already exists at {out}; pass --resume to continue it (nothing was changed)")
    if collection["config"] != fresh["config"]:
        raise GpaynError(f"cannot resume {out}: it holds {collection['config']}, enriching {src.root} with "
                         f"{cfg.added()} gives {fresh['config']}")
    rows = open_for_append(out, repair=cfg.repair)
    if rows is not None and len(rows) > src.num_episodes:
        raise GpaynError(f"{out} has {len(rows)} episodes, more than its source {src.root} ({src.num_episodes})")
    return rows is None, rows or [], collection


def _check_clip_source(collection: dict, clip_source: str | None, cfg: EnrichConfig) -> None:
    from gpayn_data.metadata import claim_clip

    if cfg.clip and clip_source is not None:
        claim_clip(collection, clip_source, cfg.out_root)  # type: ignore[arg-type]
    prev = _last_enrich(collection)
    if prev and cfg.clip and prev.get("clip_weights") not in (None, clip_source):
        raise GpaynError(f"cannot resume {cfg.out_root}: its CLIP features were made with weights "
                         f"{prev['clip_weights']}, this run loads {clip_source} (pass the same --clip-weights)")


def run(cfg: EnrichConfig) -> int:
    from tqdm import tqdm

    from gpayn_data.enrich_frames import ClipBatcher, LocalRenderer, RenderPool
    from gpayn_data.metadata import episodes, finish_run, start_run, write_collection
    from gpayn_data.recorder import EpisodeRecord
    from gpayn_data.writer import EpisodeWriter, GracefulStop

    src = Source(cfg.repo_id, cfg.root)  # type: ignore[arg-type]
    create, rows, collection = prepare(cfg, src)
    if len(rows) == src.num_episodes and not create:
        print(f"{cfg.out_root}: already has all {len(rows)} episodes of {src.root}; nothing to do")
        return 0
    t0 = time.perf_counter()  # as collect's rate: model loading and env building included
    clip = ClipBatcher(cfg.clip_weights, cfg.device, cfg.batch_size) if cfg.clip else None
    _check_clip_source(collection, clip.source if clip else None, cfg)
    writer = EpisodeWriter(cfg.out_repo_id, cfg.out_root, src.output_features(cfg.added()), create=create,
                           checkpoint_every=cfg.checkpoint_every, rows=rows)
    collection = start_run(collection, collection["config"], writer.num_episodes)
    collection["runs"][-1]["enrich"] = {
        "source": {"repo_id": cfg.repo_id, "root": str(src.root.resolve()), "episodes": src.num_episodes},
        **cfg.added(), "clip_weights": clip.source if clip else None, "device": cfg.device,
        "batch_size": cfg.batch_size, "workers": cfg.workers}
    write_collection(cfg.out_root, collection)  # type: ignore[arg-type]
    todo = range(writer.num_episodes, src.num_episodes)
    if writer.recovered:
        print(f"resuming {cfg.out_root}: {writer.num_episodes} episodes kept ({writer.recovered} from the spool)")
    bar = tqdm(total=int(src.table["length"].iloc[todo.start:].sum()), unit="frame", desc="enrich",
               dynamic_ncols=True, smoothing=0.05)
    renderer = (LocalRenderer(src.root, src.table, bar.update) if cfg.workers == 1 else
                RenderPool(src.root, cfg.workers, cfg.out_root.parent / f".{cfg.out_root.name}.frames", bar.update))
    status, written = "interrupted", 0
    try:
        with GracefulStop() as stop:
            for k, images in renderer.episodes(todo):
                frames = src.frames(k)
                if len(frames) != len(images):
                    raise GpaynError(f"episode {k}: {len(frames)} stored frames but {len(images)} replayed")
                features = clip.encode(images) if clip else None
                for t, frame in enumerate(frames):
                    if cfg.images:
                        frame[F.IMAGE] = images[t]
                    if features is not None:
                        frame[F.CLIP] = features[t]
                writer.add(EpisodeRecord(frames, src.row(k)), stop)
                written += len(frames)
                bar.set_postfix(episodes=f"{k + 1}/{src.num_episodes}", render=f"{renderer.timer.fps:.1f}/s",
                                clip=f"{clip.timer.fps:.1f}/s" if clip else "-")
        status = "complete"
    except KeyboardInterrupt:
        pass  # SIGINT/SIGTERM: the episode in flight is dropped, the finished ones are finalized below
    finally:
        bar.close()
        renderer.close()
        writer.close()
        finish_run(collection, status, len(episodes(root=cfg.out_root)))
        write_collection(cfg.out_root, collection)  # type: ignore[arg-type]
    if status != "complete":
        print(f"interrupted: {writer.num_episodes} episodes are saved in {cfg.out_root}; run the same command with "
              "--resume to continue", file=sys.stderr)
        return 130
    elapsed = time.perf_counter() - t0
    render = renderer.timer
    print(f"wrote {cfg.out_root}: {writer.num_episodes} episodes ({', '.join(k for k, v in cfg.added().items() if v)}"
          f" added to {src.root})")
    print(f"this run: {written} frames in {elapsed:.1f} s ({written / max(elapsed, 1e-9):.1f} frames/s); render "
          f"{render.fps:.2f} frames/s per worker x {cfg.workers}"
          + (f", CLIP {clip.timer.fps:.2f} frames/s (batch {cfg.batch_size}, {cfg.device}, weights {clip.source})"
             if clip else ""))
    if cfg.push:
        from gpayn_data import hub

        added = "+".join(k for k, v in cfg.added().items() if v)
        name = hub.push(cfg.out_root, cfg.push, hub=cfg.hub, message=f"enrich {cfg.repo_id} with {added}")  # type: ignore[arg-type]
        print(f"pushed dataset {cfg.push}@{name} to {hub.hub_root(cfg.hub)}")
    return 0


@cli_main(failures=(ReplayDivergence, WorkerError), resume="rerun it with --resume to continue")
def main(argv: list[str] | None = None) -> int:
    import datasets

    datasets.disable_progress_bars()  # per-episode "Map" bars would drown the progress bar
    return run(parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
