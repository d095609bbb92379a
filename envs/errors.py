"""Project-wide exceptions. ``GpaynError`` is the root; ``cli_main`` turns it into one line and exit code 2."""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable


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


def cli_main(failures: tuple[type[BaseException], ...] = (), usage: tuple[type[BaseException], ...] = (),
             interrupted: str = "interrupted") -> Callable[[Callable[..., int | None]], Callable[..., int]]:
    """Decorator giving every CLI the same exit codes: 0 done, 1 for ``failures`` (the run itself failed: a worker
    died, a replay diverged, a loss went non-finite), 2 for ``USAGE_ERRORS``, 130 on Ctrl-C; each error is printed as
    one ``error: ...`` line on stderr, never a traceback. ``failures`` are checked first (some subclass
    ``GpaynError``); ``usage`` adds exceptions that mean bad input for this command (e.g. any ``OSError``)."""

    def wrap(main: Callable[..., int | None]) -> Callable[..., int]:
        @functools.wraps(main)
        def run(*args: object, **kwargs: object) -> int:
            try:
                return main(*args, **kwargs) or 0
            except failures as exc:
                return _fail(exc, 1)
            except USAGE_ERRORS + usage as exc:
                return _fail(exc, 2)
            except KeyboardInterrupt:
                sys.stderr.write(interrupted + "\n")
                return 130

        return run

    return wrap


def _fail(exc: BaseException, code: int) -> int:
    sys.stderr.write("error: " + " ".join(str(exc).split()) + "\n")
    return code
