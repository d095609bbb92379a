"""Fault injection for the crash-safety tests: a real SIGKILL at a named point of the collection.

``GPAYN_KILL_AT="POINT:N"`` kills the process the N-th time it reaches ``POINT``; ``"POINT:N@NAME"`` only in the
writer of the dataset (or shard) folder called NAME, e.g. one worker of a ``--workers 2`` run. Points:
``spooled`` (an episode is on disk in the spool, not yet in the dataset), ``saved`` (LeRobot wrote the episode,
unfinalized), ``finalize`` (the data files have their footers, the episode metadata not yet). Unset: no effect.
"""

from __future__ import annotations

import os
import signal
from collections import Counter

ENV_VAR = "GPAYN_KILL_AT"
_hits: Counter = Counter()


def hit(point: str, where: str = "") -> None:
    spec = os.environ.get(ENV_VAR)
    if not spec:
        return
    target, _, scope = spec.partition("@")
    name, _, count = target.partition(":")
    if name != point or (scope and scope != where):
        return
    _hits[point] += 1
    if _hits[point] == int(count or 1):
        os.kill(os.getpid(), signal.SIGKILL)
