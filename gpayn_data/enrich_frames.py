"""What ``enrich`` adds to each stored episode, and where it is made.

- ``render_head``: the head-camera images of an episode, by exact replay (``render.replay``: reset with the
  episode's seed, apply its actions, every state checked against the stored one). Frame t is rendered from the state
  before action t, at the env's camera resolution, as ``collect --images`` stores it: the same scene, camera and
  renderer, so the same pixels. Nothing else is rendered (no depth, segmentation or side view; the reset's own
  depth pass is part of the replay).
- ``ClipBatcher``: CLIP embeddings of those images in batches of ``batch_size`` on one device (``collect --clip``
  encodes one image per env step).
- ``LocalRenderer`` renders in this process; ``RenderPool`` in N worker processes that render the next episodes
  while this process encodes and writes the current one. Both yield ``(episode, images)`` in episode order.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import queue
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from envs import constants as C
from envs.errors import GpaynError
from gpayn_data.render import StoredEpisode, load_episode, replay, replay_env

FrameHook = Callable[[int], None]
"""Called with the number of frames just rendered (progress)."""


class RenderStopped(GpaynError):
    """A render worker was asked to stop (the enrich run is ending)."""


@dataclass
class Timer:
    """Frames handled and the seconds spent on them (one stage of the pipeline)."""

    frames: int = 0
    seconds: float = 0.0

    @property
    def fps(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else 0.0


@dataclass
class EnvCache:
    """One replay env per (object, generator, episode cap, rotation): a scene is built once per process."""

    envs: dict = field(default_factory=dict)

    def get(self, ep: StoredEpisode):  # noqa: ANN201 - an ICubGraspEnv
        key = (ep.object, ep.generator, ep.max_episode_steps, ep.rotation)
        if key not in self.envs:
            self.envs[key] = replay_env(ep)
        return self.envs[key]

    def close(self) -> None:
        for env in self.envs.values():
            env.close()
        self.envs.clear()


def render_head(ep: StoredEpisode, env=None, on_frame: FrameHook | None = None) -> np.ndarray:  # noqa: ANN001
    """Head-camera RGB (T, H, W, 3) uint8 of the T stored frames of ``ep``, by verified replay in ``env``."""
    images = np.empty((len(ep.actions), C.CAMERA_HEIGHT, C.CAMERA_WIDTH, 3), dtype=np.uint8)

    def grab(env, t: int, info: dict) -> None:  # noqa: ANN001
        if t < len(images):
            images[t] = env.camera.rgb(env.data)
            if on_frame is not None:
                on_frame(1)

    replay(ep, grab, env)
    return images


class ClipBatcher:
    """The CLIP encoder of ``envs.perception`` applied in batches of ``batch_size`` images on ``device``.

    The offline fallback (random weights, announced by the encoder) is seeded here, so every enrich run and resume
    gets the same random tower; ``source`` says which weights are in use and is stored with the run."""

    def __init__(self, weights: str | None, device: str, batch_size: int) -> None:
        import torch

        from envs.perception.clip_flare import ClipEncoder

        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(0)
            self.encoder = ClipEncoder(weights, device)
        self.source, self.batch_size = self.encoder.source, batch_size
        self.timer = Timer()

    def encode(self, images: np.ndarray) -> np.ndarray:
        t0 = time.perf_counter()
        out = np.concatenate([self.encoder.encode(np.asarray(images[i:i + self.batch_size]))
                              for i in range(0, len(images), self.batch_size)]).astype(np.float32, copy=False)
        self.timer.frames += len(images)
        self.timer.seconds += time.perf_counter() - t0
        return out


class LocalRenderer:
    """Renders episodes one after the other in this process."""

    def __init__(self, source_root: Path, table, on_frame: FrameHook) -> None:  # noqa: ANN001 - episode table
        self.root, self.table, self.on_frame = Path(source_root), table, on_frame
        self.envs = EnvCache()
        self.timer = Timer()

    def episodes(self, indices: Iterable[int]) -> Iterator[tuple[int, np.ndarray]]:
        for k in indices:
            t0 = time.perf_counter()
            images = self._render(k)
            self.timer.frames += len(images)
            self.timer.seconds += time.perf_counter() - t0
            yield k, images

    def _render(self, k: int) -> np.ndarray:
        ep = load_episode(self.root, k, self.table)
        return render_head(ep, self.envs.get(ep), self.on_frame)

    def close(self) -> None:
        self.envs.close()


# --- worker processes --------------------------------------------------------------------------------------------
_worker: dict = {}


def _init_worker(progress: mp.Queue, stop: mp.Event, parent: int) -> None:
    import signal
    import threading

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the whole group; the main process stops us
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    _worker.update(progress=progress, stop=stop, envs=EnvCache(), tables={})
    threading.Thread(target=_exit_with_parent, args=(parent,), daemon=True).start()


def _exit_with_parent(parent: int) -> None:
    """A worker whose enrich process is gone (e.g. SIGKILL) exits: an idle one would wait for tasks forever."""
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(0)


def _report(n: int) -> None:
    if _worker["stop"].is_set():
        raise RenderStopped("enrich stopped")
    _worker["progress"].put(n)


def _render_to_file(source_root: str, index: int, path: str) -> tuple[int, float]:
    """Render episode ``index`` into the .npy file ``path`` (written atomically); returns (frames, seconds)."""
    from gpayn_data.metadata import episodes

    t0 = time.perf_counter()
    tables = _worker["tables"]
    if source_root not in tables:
        tables[source_root] = episodes(root=source_root)
    ep = load_episode(Path(source_root), index, tables[source_root])
    images = render_head(ep, _worker["envs"].get(ep), _report)
    tmp = Path(path).with_suffix(".tmp.npy")
    np.save(tmp, images)
    tmp.replace(path)
    return len(images), time.perf_counter() - t0


class RenderPool:
    """``workers`` spawned processes render the next episodes ahead (up to ``workers + 1`` in flight) into .npy
    files in ``scratch``; ``episodes`` yields them in order and deletes each file once the caller moved on."""

    def __init__(self, source_root: Path, workers: int, scratch: Path, on_frame: FrameHook) -> None:
        from gpayn_data.parallel import WorkerError

        self._worker_error = WorkerError
        self.root, self.workers, self.scratch, self.on_frame = Path(source_root), workers, Path(scratch), on_frame
        if self.scratch.exists():  # files of an interrupted run: never trusted, rendered again
            for p in self.scratch.glob("*.npy"):
                p.unlink()
        self.scratch.mkdir(parents=True, exist_ok=True)
        ctx = mp.get_context("spawn")
        self._progress: mp.Queue = ctx.Queue()
        self._stop = ctx.Event()
        self._pool = ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_worker,
                                         initargs=(self._progress, self._stop, os.getpid()))
        self.timer = Timer()
        """Frames rendered and the worker-seconds they took (``fps`` is one worker's rate)."""

    def _drain(self, timeout: float) -> None:
        try:
            self.on_frame(self._progress.get(timeout=timeout))
            while True:
                self.on_frame(self._progress.get_nowait())
        except queue.Empty:
            pass

    def episodes(self, indices: Iterable[int]) -> Iterator[tuple[int, np.ndarray]]:
        todo = iter(indices)
        pending: deque[tuple[int, Path, Future]] = deque()

        def submit() -> None:
            k = next(todo, None)
            if k is not None:
                path = self.scratch / f"{k:07d}.npy"
                pending.append((k, path, self._pool.submit(_render_to_file, str(self.root), k, str(path))))

        for _ in range(self.workers + 1):
            submit()
        while pending:
            k, path, fut = pending.popleft()
            while not fut.done():
                self._drain(0.2)
            self._drain(0.0)
            try:
                frames, seconds = fut.result()
            except BrokenProcessPool as exc:
                raise self._worker_error(f"a render worker died while rendering episode {k} ({exc}); finished "
                                         "episodes are kept: run the same command with --resume") from exc
            self.timer.frames += frames
            self.timer.seconds += seconds
            submit()
            images = np.load(path)
            path.unlink()
            yield k, images

    def close(self) -> None:
        self._stop.set()
        self._pool.shutdown(wait=True, cancel_futures=True)
        for p in self.scratch.glob("*.npy"):
            p.unlink()
        if self.scratch.is_dir() and not any(self.scratch.iterdir()):
            self.scratch.rmdir()
