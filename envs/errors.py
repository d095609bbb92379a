"""Project-wide exceptions. ``GpaynError`` is the root; CLIs turn it into one line and exit code 2."""

from __future__ import annotations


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
