"""Learners: the gradient steps of one update round run while the envs simulate, in a thread or in a process.

Updates come in bursts (1 every 10 env steps in the paper): run inline, the envs would sit idle during each one. The
training loop samples each round's batches itself (so the replay buffer is only touched by it), hands them to a
learner and goes on acting with a *copy* of the actor, refreshed at fixed points. With ``lag`` L, up to L rounds are
in flight: submitting round k first waits for round k - L and then acts with the actor as it was right after that
round (each round leaves a snapshot in one of L slots); an evaluation or checkpoint waits for every round. So the
acting policy is at most L rounds (L * ``train_freq`` env steps) old, deterministically: the same run twice, or
stopped and resumed at a checkpoint, takes the same actions, whichever learner runs the rounds. L = 1 alternates
strictly; a larger L lets the learner work through the env's resets (~0.1-0.5 s each, several rounds' worth), which
otherwise leave it idle while the loop, in turn, waits for it during plain steps.

- ``ProcessLearner`` (default on the CPU): the rounds run in a spawned process holding its own copy of the agent.
  A thread is not enough there: the env step (MuJoCo + the IK's Python), acting and the update's ~200 small torch
  ops all need the GIL, so a thread learner left the process at ~1.2 of 2 cores. The batches go over a pipe as
  NumPy bytes (~70 kB per round at the CPU budget), the actor's weights come back through one shared-memory vector,
  and the full agent state (optimizers, temperature, RNG) is pulled back only before evaluations and checkpoints.
- ``ThreadLearner``: a worker thread on the same agent (CUDA: kernels run asynchronously anyway and CUDA tensors do
  not cross processes cheaply; and methods defined where a spawned process cannot import them).
"""

from __future__ import annotations

import contextlib
import io
import multiprocessing as mp
import pickle
import time
import traceback
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import fields
from typing import Protocol

import numpy as np
import torch
from torch import Tensor
from torch.nn.utils import parameters_to_vector, vector_to_parameters

from gpayn_policies.agent import SACAgent
from gpayn_policies.buffer import Batch
from gpayn_policies.errors import NonFiniteLossError
from gpayn_policies.networks import acting_copy

Round = list[tuple[Batch, Batch | None]]


class Learner(Protocol):
    where: str
    acting_actor: torch.nn.Module
    metrics: dict
    busy_s: float  # seconds spent in update rounds

    def attach(self, agent: SACAgent) -> None:
        """Take over ``agent`` (its state after demonstrations, offline steps or a restore)."""

    def submit(self, batches: Round) -> None:
        """Wait for the round ``lag`` rounds back, refresh ``acting_actor`` from it, queue this round."""

    def sync(self, full: bool = False) -> None:
        """Wait for every queued round and refresh ``acting_actor``; ``full`` also brings the loop's agent up to date
        (weights, optimizers, temperature, counters: what evaluation and checkpoints read)."""

    def close(self) -> None: ...


def _run_round(agent: SACAgent, batches: Round) -> dict:
    metrics: dict = {}
    for batch, demo in batches:
        metrics = agent.update(batch, demo)
    return metrics


class _Ring:
    """Bookkeeping of the rounds in flight: round k writes its actor snapshot to slot k % lag."""

    def __init__(self, lag: int) -> None:
        if lag < 1:
            raise ValueError(f"lag must be >= 1, got {lag}")
        self.lag = lag
        self.submitted = 0
        self.in_flight: deque[int] = deque()  # slots of the queued rounds, oldest first

    def next_slot(self) -> int:
        slot = self.submitted % self.lag
        self.submitted += 1
        self.in_flight.append(slot)
        return slot

    @property
    def full(self) -> bool:
        return len(self.in_flight) >= self.lag


def _vector_backed_copy(actor: torch.nn.Module) -> tuple[torch.nn.Module, Tensor]:
    """An ``acting_copy`` of ``actor`` (the agent's ``acting_policy``: its actor, or IBRL's actor + BC actor + target
    critics) whose parameters are views into one flat vector (returned with it), so that copying a snapshot into the
    vector refreshes the copy in one call."""
    copy_ = acting_copy(actor)
    vector = parameters_to_vector(copy_.parameters()).detach().clone()
    vector_to_parameters(vector, copy_.parameters())
    return copy_, vector


class ThreadLearner:
    """Runs update rounds of ``agent`` in one worker thread; ``acting_actor`` is the copy the envs are driven with."""

    where = "thread"

    def __init__(self, lag: int = 1) -> None:
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="gpayn-learner")
        self._ring = _Ring(lag)
        self._pending: deque[Future] = deque()
        self.metrics: dict = {}
        self.busy_s = 0.0

    def attach(self, agent: SACAgent) -> None:
        self.agent = agent
        self.acting_actor, self._acting_vector = _vector_backed_copy(agent.acting_policy)
        self._slots = [self._acting_vector.clone() for _ in range(self._ring.lag)]

    def _timed_round(self, batches: Round, slot: int) -> dict:
        tic = time.perf_counter()
        metrics = _run_round(self.agent, batches)
        with torch.no_grad():
            self._slots[slot].copy_(parameters_to_vector(self.agent.acting_policy.parameters()))
        self.busy_s += time.perf_counter() - tic
        return metrics

    def _wait_oldest(self) -> None:
        slot = self._ring.in_flight.popleft()
        self.metrics = self._pending.popleft().result()
        with torch.no_grad():
            self._acting_vector.copy_(self._slots[slot])

    def submit(self, batches: Round) -> None:
        if self._ring.full:
            self._wait_oldest()
        if batches:
            self._pending.append(self._pool.submit(self._timed_round, batches, self._ring.next_slot()))

    def sync(self, full: bool = False) -> None:
        while self._pending:
            self._wait_oldest()

    def close(self) -> None:
        for pending in self._pending:
            pending.cancel()
        self._pool.shutdown(wait=True)


# --- the process learner ------------------------------------------------------------------------------------------
def _pack(batches: Round) -> list[tuple[list[np.ndarray | None], list[np.ndarray | None] | None]]:
    def arrays(b: Batch) -> list[np.ndarray | None]:
        return [None if (x := getattr(b, f.name)) is None else x.numpy() for f in fields(Batch)]

    return [(arrays(b), None if d is None else arrays(d)) for b, d in batches]


def _unpack(packed: list) -> Round:
    def batch(a: list[np.ndarray | None]) -> Batch:
        return Batch(*(None if x is None else torch.from_numpy(x) for x in a))

    return [(batch(b), None if d is None else batch(d)) for b, d in packed]


def _state_bytes(agent: SACAgent) -> bytes:
    buf = io.BytesIO()
    torch.save(agent.state_dict(), buf)
    return buf.getvalue()


def _load_state_bytes(agent: SACAgent, data: bytes) -> None:
    agent.load_state_dict(torch.load(io.BytesIO(data), weights_only=True))


def _serve(conn, threads: int) -> None:  # noqa: ANN001 - a Connection
    """The learner process: warm up, build the agent from the "init" message, then answer "round", "pull" and "close"
    messages until told to stop."""
    torch.set_num_threads(threads)
    torch.set_flush_denormal(True)
    _warm_up()
    kind, (spec, slots) = conn.recv()
    if kind == "close":
        return
    method_cls, obs_dim, action_dim, cfg, state = pickle.loads(spec)
    from gpayn_policies import methods

    if method_cls.name not in methods.available():
        methods.register(method_cls)
    agent = SACAgent(obs_dim, action_dim, cfg, device="cpu", method=method_cls(cfg))
    _load_state_bytes(agent, state)
    while True:
        kind, payload = conn.recv()
        if kind == "close":
            return
        if kind == "pull":
            conn.send(("state", _state_bytes(agent)))
            continue
        try:
            tic = time.perf_counter()
            slot, packed = payload
            metrics = _run_round(agent, _unpack(packed))
            with torch.no_grad():
                slots[slot].copy_(parameters_to_vector(agent.acting_policy.parameters()))
            conn.send(("done", ({k: float(v) for k, v in dict(metrics).items()}, time.perf_counter() - tic)))
        except NonFiniteLossError as exc:
            conn.send(("nonfinite", (exc.losses, exc.update)))
        except Exception:  # noqa: BLE001 - reported to the loop, which re-raises it
            conn.send(("error", traceback.format_exc()))


def _warm_up() -> None:
    """The first fused Adam step and autograd pass cost ~1 s of one-off set-up: pay it while the loop builds envs."""
    w = torch.zeros(2, requires_grad=True)
    opt = torch.optim.Adam([w], fused=True)
    (w * w).sum().backward()
    opt.step()


class LearnerProcessError(RuntimeError):
    """The learner process failed; the message carries its traceback."""


class ProcessLearner:
    """Runs update rounds in a spawned process on a copy of the attached agent (CPU only).

    The process starts (and imports torch) at construction, so that its start-up overlaps the loop's own (envs,
    demonstrations); ``attach`` then hands it the agent's state."""

    where = "process"

    def __init__(self, threads: int = 1, lag: int = 1) -> None:
        self._ring = _Ring(lag)
        self.metrics: dict = {}
        self.busy_s = 0.0
        """Seconds the learner process spent in update rounds."""
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_serve, args=(child, threads), daemon=True, name="gpayn-learner")
        self._proc.start()
        child.close()

    def attach(self, agent: SACAgent) -> None:
        """Give the process ``agent``'s current state (after demonstrations, offline steps or a restore)."""
        self.agent = agent
        self.acting_actor, self._acting_vector = _vector_backed_copy(agent.acting_policy)
        # the slots the process writes each round's actor into (shared memory; read only once that round is done)
        self._slots = [self._acting_vector.clone().share_memory_() for _ in range(self._ring.lag)]
        spec = pickle.dumps((type(agent.method), agent.obs_dim, agent.action_dim, agent.cfg, _state_bytes(agent)))
        self._conn.send(("init", (spec, self._slots)))

    @staticmethod
    def supports(cfg: object, device: torch.device | str) -> bool:
        """CPU runs whose method config a spawned process can import (not e.g. a class defined in a function)."""
        if torch.device(device).type != "cpu":
            return False
        try:
            pickle.dumps((methods_get(cfg), cfg))
        except Exception:  # noqa: BLE001
            return False
        return True

    def _receive(self) -> tuple[str, object]:
        try:
            kind, payload = self._conn.recv()
        except EOFError:
            raise LearnerProcessError(f"the learner process exited (code {self._proc.exitcode})") from None
        if kind == "nonfinite":
            raise NonFiniteLossError(*payload)
        if kind == "error":
            raise LearnerProcessError(f"update failed in the learner process:\n{payload}")
        return kind, payload

    def _wait_oldest(self) -> None:
        slot = self._ring.in_flight.popleft()
        _, (self.metrics, busy) = self._receive()
        self.busy_s += busy
        with torch.no_grad():  # a copy: vector_to_parameters would alias the shared slot the child overwrites
            self._acting_vector.copy_(self._slots[slot])

    def submit(self, batches: Round) -> None:
        if self._ring.full:
            self._wait_oldest()
        if batches:
            self._conn.send(("round", (self._ring.next_slot(), _pack(batches))))

    def sync(self, full: bool = False) -> None:
        while self._ring.in_flight:
            self._wait_oldest()
        if full:
            self._conn.send(("pull", None))
            _, state = self._receive()
            _load_state_bytes(self.agent, state)

    def close(self) -> None:
        if self._proc.is_alive():
            with contextlib.suppress(BrokenPipeError, OSError):
                self._conn.send(("close", None))
            self._proc.join(timeout=10)
            if self._proc.is_alive():
                self._proc.terminate()
        self._conn.close()


def methods_get(cfg: object) -> type:
    from gpayn_policies import methods

    return methods.method_class(cfg)  # type: ignore[arg-type]


def make_learner(kind: str | None, cfg: object, device: torch.device | str, threads: int, lag: int = 1
                 ) -> ThreadLearner | ProcessLearner:
    """The learner of a run with method config ``cfg``: ``kind`` "thread", "process" or None (a process where
    ``ProcessLearner.supports`` it), with up to ``lag`` rounds in flight. ``attach`` the agent before submitting
    rounds."""
    if kind not in (None, "thread", "process"):
        raise ValueError(f"learner must be thread or process, got {kind!r}")
    supported = ProcessLearner.supports(cfg, device)
    if kind == "process" and not supported:
        raise ValueError("a learner process needs a CPU run whose method class can be imported by name")
    if kind == "process" or (kind is None and supported):
        return ProcessLearner(threads, lag)
    return ThreadLearner(lag)
