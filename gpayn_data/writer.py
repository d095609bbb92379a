"""Write demonstration episodes into a LeRobot v3.0 dataset, in durable segments.

LeRobot writes parquet footers only at ``finalize()``, and a finalized ``LeRobotDataset`` object cannot take more
episodes (it would reopen and overwrite its last files). So the writer works in *segments*: it finalizes every
``checkpoint_every`` episodes and reopens the dataset (LeRobot's resume path, which starts new files). SIGINT and
SIGTERM are deferred while an episode is being written and then stop the collection cleanly: the episode in flight
(still in memory) is dropped and everything finished is finalized. Each episode goes through the spool first
(``gpayn_data.spool``), so a hard kill loses at most the episode in flight.
"""

from __future__ import annotations

import contextlib
import logging
import signal
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

from envs import constants as C
from envs.errors import writing
from gpayn_data import faults
from gpayn_data.lerobot_atomic import make_lerobot_metadata_atomic
from gpayn_data.metadata import DatasetError, with_episode_columns
from gpayn_data.migrate import upgrade_frame
from gpayn_data.spool import EpisodeSpool

if TYPE_CHECKING:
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


def _abandon(ds) -> None:  # noqa: ANN001 - a LeRobotDataset
    """After a failed write (a full disk): drop LeRobot's open parquet writers and buffered episode metadata without
    finalizing, which leaves what a hard kill leaves (unfinalized files; the spool holds every episode since the last
    finalization) and keeps their ``__del__`` from writing, or failing to write, at exit."""
    for owner in (ds, ds.meta):
        w = getattr(owner, "writer", None)
        if w is not None:
            w.is_open = False  # pyarrow's ParquetWriter closes (writes its footer) in ``__del__`` unless this is off
            with contextlib.suppress(Exception):
                if getattr(w, "file_handle", None) is not None:
                    w.file_handle.close()
            owner.writer = None
    with contextlib.suppress(AttributeError):
        ds.meta.metadata_buffer.clear()


def open_dataset(repo_id: str, root: Path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset(repo_id, root=root, video_backend="pyav")


class EpisodeWriter:
    """Appends ``EpisodeRecord``s to one dataset; ``rows`` mirrors its per-episode table (``meta/episodes``).

    Episodes left in the spool by a hard kill are re-added first (``recovered`` counts them)."""

    def __init__(self, repo_id: str, root: Path, features: dict, *, create: bool, checkpoint_every: int = 20,
                 rows: list[dict] | None = None) -> None:
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        make_lerobot_metadata_atomic()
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
        for frame in record.frames:  # (a spool left by gpayn format 1 holds its frames in that layout)
            self.ds.add_frame(upgrade_frame(frame))
        try:
            with (faults.write_site("episode", self.root / "data", self.root.name), _fast_embed_images(),
                  with_episode_columns(self.ds, record.row)):
                self.ds.save_episode()
        except Exception:
            self._drop()  # what LeRobot has written of this segment may be torn: never finalized
            raise
        self.rows.append({"episode_index": len(self.rows), **record.row})  # at once: ``close`` after an error
        self._pending += 1  # finalizes what LeRobot holds, and the table must match it
        faults.hit("saved", self.root.name)
        if self._pending >= self.checkpoint_every:
            self.checkpoint()

    def checkpoint(self) -> None:
        """Finalize what is written (durable on disk), release it from the spool, let the next write reopen."""
        if self.ds is not None:
            if faults.active():  # the test point between the data and the metadata footers
                close_meta = self.ds.meta._close_writer  # noqa: SLF001

                def close_with_fault() -> None:
                    faults.hit("finalize", self.root.name, self.root / "meta/episodes")
                    close_meta()

                self.ds.meta._close_writer = close_with_fault  # noqa: SLF001
            try:
                with writing(self.root):
                    self.ds.finalize()
            except Exception:
                self._drop()
                raise
            self.ds = None
        elif self._pending:  # dropped after a failed write: the spool keeps these episodes for the resume
            return
        self.spool.release(len(self.rows))
        self._pending = 0

    def _drop(self) -> None:
        """Give up the unfinalized segment after a failed write (``_abandon``); ``close`` then finalizes nothing and
        the spool keeps the segment's episodes, as after a hard kill."""
        if self.ds is not None:
            _abandon(self.ds)
            self.ds = None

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


