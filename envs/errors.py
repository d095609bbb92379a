"""Project-wide exceptions. ``GpaynError`` is the root; ``cli_main`` turns it into one line and exit code 2, and a
full disk (``ENOSPC``, however deep it is wrapped) into one line naming the file and the free space, exit code 1."""

from __future__ import annotations

import contextlib
import errno
import functools
import os
import shutil
import sys
from collections.abc import Callable, Iterator
from pathlib import Path


class GpaynError(Exception):
    """Root of every error gpayn raises on purpose."""


class ModelBuildError(GpaynError):
    """The MuJoCo world could not be built (missing package, bad mesh, ...)."""


class InvalidChoiceError(GpaynError, ValueError):
    """A named choice (object, mode, generator) is not one of the valid ones; the message lists them."""

    def __init__(self, what: str, value: object, choices: object) -> None:
        choices = sorted(choices)  # type: ignore[call-overload]
        super().__init__(f"unknown {what} {value!r}; valid choices: {', '.join(map(str, choices))}")
        self.value = value
        self.choices = choices


class IKFailure(GpaynError):
    """The IK could not bring the end-effector within the failure residual of its target."""


USAGE_ERRORS: tuple[type[BaseException], ...] = (GpaynError, FileExistsError, FileNotFoundError, PermissionError)
"""What a user fixes by changing the command (bad value, missing input, output already there): exit code 2."""


_DISK_FULL_TEXTS = ("No space left on device", "os error 28", "StorageFull")
"""How a full disk reads in errors that are not an ``OSError`` (safetensors' ``SafetensorError``, git's stderr)."""


def disk_full(exc: BaseException) -> OSError | None:
    """The ``ENOSPC`` error behind ``exc`` (itself, its ``__cause__``/``__context__`` chain, or a library error whose
    text says "No space left on device"), or None when the disk was not full. Of several (a clean-up that failed
    too), the first one that names a file: where the disk filled up."""
    seen: set[int] = set()
    found: list[OSError] = []
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        if isinstance(e, OSError) and e.errno == errno.ENOSPC:
            found.append(e)
        elif any(text in str(e) for text in _DISK_FULL_TEXTS):
            found.append(OSError(errno.ENOSPC, os.strerror(errno.ENOSPC)))
        e = e.__cause__ or e.__context__
    named = [f for f in found if f.filename]
    return named[-1] if named else (found[0] if found else None)


@contextlib.contextmanager
def writing(path: str | os.PathLike[str]) -> Iterator[None]:
    """Within the block, a full disk is raised as ``OSError(ENOSPC)`` naming ``path`` when the error itself names
    no file (pyarrow's, safetensors' and git's do not), so the one line says where the disk filled up."""
    try:
        yield
    except Exception as exc:
        full = disk_full(exc)
        if full is None or full.filename:
            raise
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path)) from exc


def free_bytes(path: str | os.PathLike[str]) -> int:
    """Free bytes on the file system holding ``path`` (its nearest existing parent; the working directory)."""
    p = Path(path).absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return shutil.disk_usage(p).free


def _size(n: int) -> str:
    return f"{n / 1e9:.1f} GB" if n >= 1e9 else f"{n / 1e6:.1f} MB"


def disk_full_line(exc: BaseException, resume: str = "rerun the same command to resume") -> str | None:
    """The one line a full disk gets (None when ``exc`` is not one): the file, the free space, what was kept and how
    to go on, e.g. ``error: disk full writing out/x.parquet (12.0 MB free): nothing finished was lost; free space and
    rerun the same command to resume``."""
    full = disk_full(exc)
    if full is None:
        return None
    where = os.fsdecode(full.filename) if full.filename else None
    what = f"writing {where} ({_size(free_bytes(where))} free)" if where else \
        f"({_size(free_bytes('.'))} free in the working directory; the error named no file)"
    return f"error: disk full {what}: nothing finished was lost; free space and {resume}"


def cli_main(failures: tuple[type[BaseException], ...] = (), usage: tuple[type[BaseException], ...] = (),
             interrupted: str = "interrupted", resume: str | None = None,
             ) -> Callable[[Callable[..., int | None]], Callable[..., int]]:
    """Decorator giving every CLI the same exit codes: 0 done, 1 for ``failures`` (the run itself failed: a worker
    died, a replay diverged, a loss went non-finite) and for a full disk, 2 for ``USAGE_ERRORS``, 130 on Ctrl-C; each
    error is printed as one ``error: ...`` line on stderr, never a traceback. A full disk (``disk_full``) is checked
    first (an ``OSError`` may be bad input for ``usage``, ``ENOSPC`` never is), then ``failures`` (some subclass
    ``GpaynError``); ``usage`` adds exceptions that mean bad input for this command (e.g. any ``OSError``).
    ``resume`` says how to go on after a full disk (default: what ``interrupted`` says after its ``"; "``, e.g.
    train's "rerun with --resume to continue from the last checkpoint", else "rerun the same command to resume")."""
    if resume is None:
        resume = interrupted.partition("; ")[2] or "rerun the same command to resume"

    def wrap(main: Callable[..., int | None]) -> Callable[..., int]:
        @functools.wraps(main)
        def run(*args: object, **kwargs: object) -> int:
            try:
                return main(*args, **kwargs) or 0
            except KeyboardInterrupt:
                sys.stderr.write(interrupted + "\n")
                return 130
            except Exception as exc:
                line = disk_full_line(exc, resume)
                if line is not None:
                    sys.stderr.write(line + "\n")
                    return 1
                if isinstance(exc, failures):
                    return _fail(exc, 1)
                if isinstance(exc, USAGE_ERRORS + usage):
                    return _fail(exc, 2)
                raise

        return run

    return wrap


def _fail(exc: BaseException, code: int) -> int:
    sys.stderr.write("error: " + " ".join(str(exc).split()) + "\n")
    return code
