"""Write demonstration episodes into a LeRobot v3.0 dataset, durably.

LeRobot writes parquet footers only at ``finalize()``, and a finalized ``LeRobotDataset`` object cannot take more
episodes (it would reopen and overwrite its last files). So the writer works in *segments*: it finalizes every
``checkpoint_every`` episodes and reopens the dataset (LeRobot's resume path, which starts new files). SIGINT and
SIGTERM are deferred while an episode is being written and then stop the collection cleanly: the episode in flight
(still in memory) is dropped and everything finished is finalized.

A hard kill (SIGKILL, power loss) loses at most the episode in flight: every finished episode is first written to
a *spool* next to the dataset (``.<name>.spool/<index>.pkl``, atomically) and removed from it only once a
finalization made it durable in the dataset. On resume, ``open_for_append`` drops the dataset's unfinalized tail
(``repair_dataset``; before the first finalization that is the whole folder) and the writer re-adds the spooled
episodes, in order, before recording new ones.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import pickle
import shutil
import signal
import warnings
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq

from envs import constants as C
from gpayn_data import faults
from gpayn_data.metadata import DatasetError, write_episode_table
from gpayn_data.recorder import EpisodeRecord

log = logging.getLogger(__name__)

FPS = round(1.0 / (C.TIMESTEP * C.N_SUBSTEPS))
ROBOT_TYPE = "icub_v2_5_right_hand_sim"


class Interrupted(KeyboardInterrupt):
    """Collection stopped by SIGINT/SIGTERM; finished episodes are safe."""


class GracefulStop:
    """Turns SIGINT/SIGTERM into ``Interrupted``, but never in the middle of a dataset write."""

    def __init__(self) -> None:
        self.requested = False
        self._writing = False
        self._old: dict[int, object] = {}

    def __enter__(self) -> GracefulStop:
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._old[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)  # type: ignore[arg-type]

    def _handle(self, signum: int, frame: object) -> None:
        self.requested = True
        if not self._writing:
            raise Interrupted(f"signal {signum}")

    def writing(self, active: bool) -> None:
        self._writing = active
        if not active and self.requested:
            raise Interrupted("stop requested")


@contextlib.contextmanager
def _fast_embed_images():
    """Skip LeRobot's per-row ``embed_images`` pass when an episode has no ``image``-typed feature.

    LeRobot 0.4.4 maps ``embed_table_storage`` over every row of every saved episode (``batched=False``), which
    costs ~5 ms per frame with our 17 features although there is nothing to embed (videos are not stored in the
    parquet). The pass is kept unchanged whenever an image feature is present.
    """
    from lerobot.datasets import lerobot_dataset as lrd

    import datasets

    original = lrd.embed_images

    def embed_if_needed(dataset: datasets.Dataset) -> datasets.Dataset:
        if any(isinstance(f, datasets.Image) for f in dataset.features.values()):
            return original(dataset)
        return dataset

    lrd.embed_images = embed_if_needed
    try:
        with warnings.catch_warnings():
            # LeRobot's stats histogram of bool features warns on every episode; the conversion is intended.
            warnings.filterwarnings("ignore", message="Converting input from bool", category=RuntimeWarning)
            yield
    finally:
        lrd.embed_images = original


def open_dataset(repo_id: str, root: Path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset(repo_id, root=root, video_backend="pyav")


class EpisodeSpool:
    """Finished episodes kept on disk until a finalization makes them durable in the dataset."""

    def __init__(self, root: Path) -> None:
        self.dir = Path(root).parent / f".{Path(root).name}.spool"

    def put(self, index: int, record: EpisodeRecord) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)
        tmp = self.dir / f".{index:07d}.tmp"
        with tmp.open("wb") as f:
            pickle.dump(record, f, protocol=pickle.HIGHEST_PROTOCOL)
            f.flush()
            os.fsync(f.fileno())
        tmp.replace(self.dir / f"{index:07d}.pkl")

    def _files(self) -> list[tuple[int, Path]]:
        return sorted((int(p.stem), p) for p in self.dir.glob("*.pkl")) if self.dir.is_dir() else []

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


def open_for_append(root: Path) -> list[dict] | None:
    """The episode rows of the dataset at ``root`` after dropping its unfinalized tail, or None when nothing durable
    is there (no dataset yet, or killed before its first finalization: the folder is removed) and it must be
    created. The spool, outside the folder, keeps the finished episodes either way."""
    from gpayn_data.metadata import episodes

    root = Path(root)
    if not (root / "meta/info.json").is_file():
        if root.exists():
            shutil.rmtree(root)
        return None
    kept = repair_dataset(root)
    if kept >= 0:
        log.warning("repaired %s after an unclean stop: %d finalized episodes kept", root, kept)
    if not sorted((root / "meta/episodes").glob("chunk-*/file-*.parquet")):
        log.warning("%s holds no finalized episode; starting it again (finished episodes are in the spool)", root)
        shutil.rmtree(root)
        return None
    return episodes(root=root).to_dict("records")


class EpisodeWriter:
    """Appends ``EpisodeRecord``s to one dataset; ``rows`` mirrors the per-episode table.

    Episodes left in the spool by a hard kill are re-added first (``recovered`` counts them)."""

    def __init__(self, repo_id: str, root: Path, features: dict, *, create: bool, checkpoint_every: int = 20,
                 rows: list[dict] | None = None) -> None:
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        self.repo_id, self.root, self.checkpoint_every = repo_id, Path(root), max(1, checkpoint_every)
        self.rows = list(rows or [])
        self._pending = 0
        if create:
            self.ds = LeRobotDataset.create(repo_id, fps=FPS, features=features, root=self.root,
                                            robot_type=ROBOT_TYPE, use_videos=any(
                                                f["dtype"] == "video" for f in features.values()),
                                            video_backend="pyav")
        else:
            self.ds = open_dataset(repo_id, self.root)
            self._check_features(features)
        if len(self.rows) != self.ds.meta.total_episodes:
            raise DatasetError(f"episode table has {len(self.rows)} rows but the dataset has "
                               f"{self.ds.meta.total_episodes} episodes")
        self.spool = EpisodeSpool(self.root)
        self.spool.release(len(self.rows))  # finalized before the kill
        recovered = self.spool.pending(len(self.rows))
        for record in recovered:
            self._write(record)
        self.recovered = len(recovered)
        if recovered:
            log.warning("re-added %d finished episodes from %s", len(recovered), self.spool.dir)

    def _check_features(self, features: dict) -> None:
        have = {k: (v["dtype"], tuple(v["shape"])) for k, v in self.ds.meta.features.items() if k in features}
        want = {k: (v["dtype"], tuple(v["shape"])) for k, v in features.items()}
        if have != want:
            missing = sorted(set(want) - set(have))
            extra = sorted(set(self.ds.meta.features) - set(want) - {"timestamp", "frame_index", "episode_index",
                                                                      "index", "task_index"})
            raise DatasetError(f"dataset at {self.root} has other features (missing {missing}, extra {extra}); "
                               "use the same --images/--clip options as when it was created")

    @property
    def num_episodes(self) -> int:
        return len(self.rows)

    def add(self, record: EpisodeRecord, stop: GracefulStop | None = None) -> None:
        if stop:
            stop.writing(True)
        try:
            self.spool.put(len(self.rows), record)
            faults.hit("spooled", self.root.name)
            self._write(record)
        finally:
            if stop:
                stop.writing(False)

    def _write(self, record: EpisodeRecord) -> None:
        if self.ds is None:
            self.ds = open_dataset(self.repo_id, self.root)
        for frame in record.frames:
            self.ds.add_frame(frame)
        with _fast_embed_images():
            self.ds.save_episode()
        faults.hit("saved", self.root.name)
        self.rows.append({"episode_index": len(self.rows), **record.row})
        self._pending += 1
        if self._pending >= self.checkpoint_every:
            self.checkpoint()

    def checkpoint(self) -> None:
        """Finalize what is written (durable on disk), release it from the spool, let the next write reopen."""
        if self.ds is not None:
            if os.environ.get(faults.ENV_VAR):  # the test point between the data and the metadata footers
                close_meta = self.ds.meta._close_writer  # noqa: SLF001

                def close_with_fault() -> None:
                    faults.hit("finalize", self.root.name)
                    close_meta()

                self.ds.meta._close_writer = close_with_fault  # noqa: SLF001
            self.ds.finalize()
            self.ds = None
        write_episode_table(self.root, self.rows)
        self.spool.release(len(self.rows))
        self._pending = 0

    def close(self) -> None:
        if self.ds is not None and self.ds.episode_buffer is not None and self.ds.episode_buffer.get("size", 0):
            self.ds.clear_episode_buffer()
        self.checkpoint()


def record_into(writer: EpisodeWriter, cfg, episodes: range, on_episode) -> None:  # noqa: ANN001
    """Record episodes ``k in episodes`` (object ``cfg.object_of(k)``, seed ``cfg.seed_of(k)``) into ``writer``.

    SIGINT/SIGTERM raise ``Interrupted`` between episodes (never inside a write); the writer is closed either way.
    """
    from envs.demonstrator import ScriptedDemonstrator
    from gpayn_data.recorder import make_env, record_episode

    envs: dict = {}
    demo = ScriptedDemonstrator()
    try:
        with GracefulStop() as stop:
            for k in episodes:
                obj = cfg.object_of(k)
                if obj not in envs:
                    envs[obj] = make_env(obj, cfg.generator, images=cfg.images, clip=cfg.clip,
                                           max_episode_steps=cfg.max_episode_steps)
                record = record_episode(envs[obj], demo, cfg.seed_of(k))
                writer.add(record, stop)
                on_episode(record.row)
    finally:
        writer.close()
        for env in envs.values():
            env.close()


def _parquet_ok(path: Path) -> bool:
    try:
        pq.ParquetFile(path)
        return True
    except Exception:  # noqa: BLE001 - any read failure means a broken file
        return False


def repair_dataset(root: Path) -> int:
    """Drop the unfinalized tail of a dataset left by a hard kill; returns the number of episodes kept.

    Footer-less parquet files (data and episode metadata) are deleted, together with data and video files that no
    remaining episode references; ``info.json`` counters and ``stats.json`` are recomputed from what is left.
    """
    from lerobot.datasets.compute_stats import aggregate_stats
    from lerobot.datasets.utils import write_stats

    root = Path(root)
    broken = [p for p in sorted(root.glob("**/*.parquet")) if p.parent.name != "meta" and not _parquet_ok(p)]
    if not broken:
        return -1
    for p in broken:
        log.warning("removing unfinalized file %s", p)
        p.unlink()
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
    info_path.write_text(json.dumps(info, indent=4))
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
