"""Fault injection for the crash-safety tests: a real SIGKILL, or an ordinary error, at a named point of a collection.

``GPAYN_KILL_AT="POINT:N"`` kills the process the N-th time it reaches ``POINT``; ``"POINT:N@NAME"`` only in the
writer of the dataset (or shard) folder called NAME, e.g. one worker of a ``--workers 2`` run. ``GPAYN_FAIL_AT`` takes
the same spec and raises ``InjectedFault`` there instead (a bug or a failing disk rather than a kill). Points:
``spooled`` (an episode is on disk in the spool, not yet in the dataset), ``saved`` (LeRobot wrote the episode,
unfinalized), ``finalize`` (the data files have their footers, the episode metadata not yet). Unset: no effect.
"""

from __future__ import annotations

import os
import signal
from collections import Counter

ENV_VAR = "GPAYN_KILL_AT"
FAIL_VAR = "GPAYN_FAIL_AT"
_hits: Counter = Counter()


class InjectedFault(RuntimeError):
    """The error ``GPAYN_FAIL_AT`` raises."""


def active() -> bool:
    """Whether any fault is armed (the writer adds its ``finalize`` hook only then)."""
    return bool(os.environ.get(ENV_VAR) or os.environ.get(FAIL_VAR))


def hit(point: str, where: str = "") -> None:
    for var in (ENV_VAR, FAIL_VAR):
        target, _, scope = os.environ.get(var, "").partition("@")
        name, _, count = target.partition(":")
        if not target or name != point or (scope and scope != where):
            continue
        _hits[var, point] += 1
        if _hits[var, point] != int(count or 1):
            continue
        if var == ENV_VAR:
            os.kill(os.getpid(), signal.SIGKILL)
        raise InjectedFault(f"injected fault at {point!r} (hit {count or 1}) in {where or 'the collection'}")
