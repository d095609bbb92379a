"""Errors raised on purpose by ``gpayn_policies``; all derive from the project root ``GpaynError``."""

from __future__ import annotations

from envs.errors import GpaynError


class PolicyConfigError(GpaynError, ValueError):
    """A training config field has an invalid value; the message names the field and the fix."""


class NonFiniteLossError(GpaynError, FloatingPointError):
    """A loss became NaN or infinite during an update; training cannot continue from these weights."""

    def __init__(self, losses: dict[str, float], update: int) -> None:
        bad = ", ".join(f"{name}={value}" for name, value in losses.items())
        super().__init__(
            f"non-finite loss at update {update}: {bad}. The optimizer steps of this update have already run, "
            "so resume from the last checkpoint (lower the learning rates or check the rewards/observations)."
        )
        self.losses = losses
        self.update = update


class ReplayBufferError(GpaynError, ValueError):
    """A replay-buffer operation cannot be done (shape mismatch, too few rows, no room left for protected demos)."""
