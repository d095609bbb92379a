"""Fault injection for the crash-safety tests: a real SIGKILL, an ordinary error or a full disk at a named point.

``GPAYN_KILL_AT="POINT:N"`` kills the process the N-th time it reaches ``POINT``; ``"POINT:N@NAME"`` only in the
writer of the dataset (or shard) folder called NAME, e.g. one worker of a ``--workers 2`` run. ``GPAYN_FAIL_AT`` takes
the same spec and raises ``InjectedFault`` there instead (a bug or a failing disk rather than a kill), and
``GPAYN_ENOSPC_AT`` raises ``OSError(ENOSPC)`` naming the file being written (what a full disk raises). Unset: no
effect. Points:

- ``spooled``: an episode is on disk in the spool, not yet in the dataset; ``saved``: LeRobot wrote the episode,
  unfinalized; ``finalize``: the data files have their footers, the episode metadata not yet (collect, enrich);
- write sites, where a full disk is injected (any of the three works at each; each is hit as its write starts):
  ``spool`` (an episode's spool file, created empty), ``episode`` (LeRobot writing an episode's frames, earlier
  episodes of the segment written unfinalized), ``collection`` (each ``write_json``: ``meta/gpayn_collection.json``,
  ``info.json``'s copy of it, the shard plan), ``edit`` (hit 1: before LeRobot writes the edited dataset; hit 2:
  after, before gpayn's columns are back), ``checkpoint`` (a training checkpoint, its weights written, its configs
  not), ``push`` (a hub revision, before git stores anything).
"""

from __future__ import annotations

import contextlib
import errno
import os
import signal
from collections import Counter
from collections.abc import Iterator

from envs.errors import writing

ENV_VAR = "GPAYN_KILL_AT"
FAIL_VAR = "GPAYN_FAIL_AT"
ENOSPC_VAR = "GPAYN_ENOSPC_AT"
_hits: Counter = Counter()


class InjectedFault(RuntimeError):
    """The error ``GPAYN_FAIL_AT`` raises."""


def active() -> bool:
    """Whether any fault is armed (the writer adds its ``finalize`` hook only then)."""
    return any(os.environ.get(v) for v in (ENV_VAR, FAIL_VAR, ENOSPC_VAR))


def hit(point: str, where: str = "", path: str | os.PathLike[str] | None = None) -> None:
    """Reached ``point`` (in the writer of folder ``where``, writing ``path``): fire the fault armed there, if any."""
    for var in (ENV_VAR, FAIL_VAR, ENOSPC_VAR):
        target, _, scope = os.environ.get(var, "").partition("@")
        name, _, count = target.partition(":")
        if not target or name != point or (scope and scope != where):
            continue
        _hits[var, point] += 1
        if _hits[var, point] != int(count or 1):
            continue
        if var == ENV_VAR:
            os.kill(os.getpid(), signal.SIGKILL)
        if var == ENOSPC_VAR:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), os.fspath(path or where or point))
        raise InjectedFault(f"injected fault at {point!r} (hit {count or 1}) in {where or 'the collection'}")


@contextlib.contextmanager
def write_site(point: str, path: str | os.PathLike[str], where: str = "") -> Iterator[None]:
    """A block that writes ``path``: faults armed at ``point`` fire first, and a full disk inside the block is raised
    as ``OSError(ENOSPC)`` naming ``path`` when the library's own error names no file (``envs.errors.writing``)."""
    with writing(path):
        hit(point, where, path)
        yield
