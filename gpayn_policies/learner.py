"""The learner thread: the gradient steps of one update round run while the main thread steps the envs.

Updates come in bursts (1 every 10 env steps in the paper): run inline, the envs would sit idle during each one. Here
the main thread samples the round's batches (so the replay buffer is only touched by it), hands them to one worker
thread and goes on acting with a *copy* of the actor, refreshed at fixed points: when the next round is due and
before an evaluation or checkpoint, after waiting for the running round. So the acting policy lags the learner by
at most one round (``train_freq`` env steps), deterministically: the same run twice, or stopped and resumed at a
checkpoint, takes the same actions. PyTorch releases the GIL inside its kernels and the main thread mostly waits
for the env processes, so the two overlap on separate cores.
"""

from __future__ import annotations

import copy
from concurrent.futures import Future, ThreadPoolExecutor

import torch

from gpayn_policies.agent import SACAgent
from gpayn_policies.buffer import Batch


class BackgroundLearner:
    """Runs update rounds of ``agent`` in one worker thread; ``acting_actor`` is the copy the envs are driven with."""

    def __init__(self, agent: SACAgent) -> None:
        self.agent = agent
        self.acting_actor = copy.deepcopy(agent.actor).requires_grad_(False)
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="gpayn-learner")
        self._pending: Future | None = None
        self.metrics: dict = {}

    def _round(self, batches: list[tuple[Batch, Batch | None]]) -> dict:
        metrics: dict = {}
        for batch, demo in batches:
            metrics = self.agent.update(batch, demo)
        return metrics

    def submit(self, batches: list[tuple[Batch, Batch | None]]) -> None:
        """Wait for the running round, refresh the acting copy, start this round in the background."""
        self.sync()
        if batches:
            self._pending = self._pool.submit(self._round, batches)

    def sync(self) -> None:
        """Wait for the running round (re-raising its errors) and copy the learner's actor into the acting one."""
        if self._pending is not None:
            pending, self._pending = self._pending, None
            self.metrics = pending.result()
        with torch.no_grad():
            for dst, src in zip(self.acting_actor.parameters(), self.agent.actor.parameters(), strict=True):
                dst.copy_(src)

    def close(self) -> None:
        if self._pending is not None:
            self._pending.cancel()
        self._pool.shutdown(wait=True)
