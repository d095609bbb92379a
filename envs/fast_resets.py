"""``FastResets``: an ``ICubGraspEnv`` whose resets are computed ahead in a helper process, or remembered by seed.

A superquadric reset costs ~0.5 s (the fit, the depth read-back, the approach), so a training run spends about half
its env time resetting, while the second core of a 2-core machine waits. The result of a reset depends only on its
seed or, for a seedless reset, on ``np_random``'s state (``ICubGraspEnv.start_episode``), and the steps of an
episode never draw from ``np_random``. So the moment an episode starts, the state the *next* seedless reset starts
from is known: a helper process with its own copy of the env computes that reset while the episode runs, and the
next ``reset`` restores it (``EpisodeStart``) instead of computing it. Any other reset (a new seed, a state that no
longer matches) is computed here as before, so episodes are bit-identical with and without the helper (tested).

``memo=True`` keeps every seeded reset's result: evaluation replays the same seeds at every evaluation of a run.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import multiprocessing as mp
import os
from collections import Counter
from typing import Any

import gymnasium as gym

from envs.episode_start import EpisodeStart, stats_delta
from envs.make import SINGLE_THREAD_VARS

log = logging.getLogger(__name__)


def _rng_state(env: gym.Env) -> dict:
    return env.unwrapped.np_random.bit_generator.state


def _compute(env: Any, seed: int | None, rng_state: dict | None) -> EpisodeStart:
    """Run ``start_episode`` on ``env`` (from ``seed``, or from ``rng_state`` when seedless) and capture it."""
    if rng_state is not None:
        env.np_random.bit_generator.state = rng_state
    before = dataclasses.replace(env.ik.stats)
    env.start_episode(seed)
    start = env.episode_start()
    start.ik_stats = stats_delta(before, env.ik.stats)
    return start


def _serve(conn: Any, kwargs: dict) -> None:
    """The helper process: one env, one request at a time (``None`` ends it)."""
    from envs import ICubGraspEnv

    env = ICubGraspEnv(**kwargs)
    try:
        while (request := conn.recv()) is not None:
            try:
                answer = _compute(env, None, request)
            except Exception as exc:  # noqa: BLE001 - reported to the env, which then computes the reset itself
                answer = f"{type(exc).__name__}: {exc}"
            conn.send(answer)
    except (EOFError, OSError, KeyboardInterrupt):  # the env closed its end (or its process ended)
        pass
    finally:
        env.close()


class FastResets(gym.Wrapper):
    """Resets computed ahead (``prefetch``: one helper process) and/or remembered by seed (``memo``).

    ``stats`` counts ``prefetched`` (restored from the helper), ``remembered`` (from the memo) and ``computed``
    (run here) resets.
    """

    def __init__(self, env: gym.Env, env_kwargs: dict, *, prefetch: bool = True, memo: bool = False) -> None:
        super().__init__(env)
        self._memo: dict[int, EpisodeStart] | None = {} if memo else None
        self._pending: dict | None = None  # the rng state the helper is computing a reset from
        self._conn = self._proc = None
        self.stats: Counter = Counter()
        # The helper starts at the first seedless reset (the first auto-reset): a run whose episodes never end, or
        # whose resets are all seeded (evaluation), never pays for its start-up (~3 s of CPU).
        self._helper_kwargs = {**env_kwargs, "encode_clip": False, "render_mode": None, "include_images": False,
                               "seed": None} if prefetch else None

    def _start_helper(self) -> None:
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe()
        with _single_threaded():
            self._proc = ctx.Process(target=_serve, args=(child, self._helper_kwargs), daemon=True,
                                     name="gpayn-reset-prefetch")
            self._proc.start()
        child.close()
        self._helper_kwargs = None  # started once; if it dies, resets are computed here

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        core = self.env.unwrapped
        seed = core.episode_seed(seed)
        start = self._take(seed, None if seed is not None else _rng_state(core))
        if start is not None:
            core.restore_episode_start(start)
        else:
            self.stats["computed"] += 1
            if self._memo is not None and seed is not None:
                self._memo[seed] = start = _compute(core, seed, None)
            else:
                core.start_episode(seed)
        if seed is None and self._helper_kwargs is not None:
            self._start_helper()
        if self._conn is not None:  # the next seedless reset starts from the state this one left
            state = _rng_state(core)
            try:
                self._conn.send(state)
                self._pending = state
            except OSError:
                log.warning("the reset helper process ended; resets are computed here from now on")
                self._stop_helper()
        return core.first_observation()

    def _take(self, seed: int | None, rng_state: dict | None) -> EpisodeStart | None:
        if seed is not None and self._memo is not None and seed in self._memo:
            self.stats["remembered"] += 1
            return self._memo[seed]
        if self._pending is None:
            return None
        pending, self._pending = self._pending, None
        try:
            start = self._conn.recv()  # always drained, so requests and answers stay paired
        except (EOFError, OSError):
            log.warning("the reset helper process ended; resets are computed here from now on")
            self._stop_helper()
            return None
        if isinstance(start, str):
            log.warning("the reset helper process failed (%s); this reset is computed here", start)
            return None
        if seed is None and rng_state == pending:
            self.stats["prefetched"] += 1
            return start
        return None

    def close(self) -> None:
        self._stop_helper()
        super().close()

    def _stop_helper(self) -> None:
        if self._conn is None:
            return
        with contextlib.suppress(OSError):
            self._conn.send(None)
        self._proc.join(timeout=5)
        if self._proc.is_alive():
            self._proc.terminate()
        self._conn.close()
        self._conn = self._proc = self._pending = None


@contextlib.contextmanager
def _single_threaded():
    """One BLAS/OpenMP thread in the helper (set before it imports numpy), so it takes at most one core."""
    saved = {k: os.environ.get(k) for k in SINGLE_THREAD_VARS}
    os.environ.update(dict.fromkeys(SINGLE_THREAD_VARS, "1"))
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
