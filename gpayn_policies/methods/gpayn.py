"""G-PAYN (Ceola et al. 2023): SAC whose replay buffer starts full of automatically collected demonstrations.

The update is SAC's; only the data differs. As in the reference, the demos *are* the agent buffer and online rows
overwrite them oldest first (``demo_replacement="fifo_demos_first"``); ``"keep_demos"`` protects them instead, and
with it ``demo_fraction`` fixes the demos' share of every batch (``SACConfig``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

from gpayn_policies.config import SACConfig
from gpayn_policies.errors import PolicyConfigError
from gpayn_policies.methods import register
from gpayn_policies.methods.base import into_agent_buffer
from gpayn_policies.methods.sac import SAC

DemoReplacement = Literal["fifo_demos_first", "keep_demos"]


@dataclass
class GPAYNConfig(SACConfig):
    method: ClassVar[str] = "gpayn"

    demo_replacement: DemoReplacement = "fifo_demos_first"
    """"fifo_demos_first" (reference: online rows overwrite the oldest rows, i.e. the demos, first) or
    "keep_demos" (demos are never overwritten; online rows recycle the online part only)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        self._check_choice("demo_replacement", self.demo_replacement, DemoReplacement)
        if self.demo_fraction is not None and self.demo_replacement != "keep_demos":
            raise PolicyConfigError(f"demo_fraction {self.demo_fraction} draws from the demos in every batch, so they "
                                    "must not be overwritten: set demo_replacement: keep_demos too")


@register
class GPAYN(SAC):
    name = "gpayn"
    config_class = GPAYNConfig
    demos = "agent_buffer"
    place_demos = into_agent_buffer
    demos_in_agent_buffer = True
    summary = "SAC with the replay buffer pre-filled from the demo dataset (the paper's method)"

    @property
    def keep_demos(self) -> bool:
        return self.cfg.demo_replacement == "keep_demos"
