"""RLPD-style G-PAYN: the same automatically collected demonstrations, used as RLPD (Ball et al. 2023) uses prior data.

Differences from G-PAYN (whose update is plain SAC on a buffer that starts full of demos):

- **symmetric sampling**: every batch is half demonstrations (a separate buffer, never overwritten) and half online
  rows, so the demos keep their weight however much online data arrives (in G-PAYN they fall from 100 % of the
  samples to ~20 % within the CPU budget's 100k steps);
- **LayerNorm critics**: bounds Q-value extrapolation, RLPD's fix for the divergence of naive prefilled SAC;
- **a higher update-to-data ratio**: 1 gradient step per env step (G-PAYN: 1 per 10; RLPD uses 20 with a 10-critic
  ensemble, which 2 CPU cores cannot afford);
- **no entropy term in the TD target** and target entropy -|A|/2, RLPD's settings for sparse-reward tasks.

The update itself is SAC's (``methods/sac.py``): only the data and the knobs differ.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from gpayn_policies.config import SACConfig
from gpayn_policies.errors import PolicyConfigError
from gpayn_policies.methods import register
from gpayn_policies.methods.sac import SAC


@dataclass
class RLPDConfig(SACConfig):
    method: ClassVar[str] = "rlpd"

    demo_ratio: float = 0.5
    """Share of every batch drawn from the demonstrations (RLPD: 0.5, "symmetric sampling")."""
    critic_layer_norm: bool = True
    train_freq: int = 1
    backup_entropy: bool = False
    target_entropy: float | None = -7.5
    """-|A| / 2 for the 15-D iCub action, as RLPD."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 0.0 < self.demo_ratio < 1.0:
            raise PolicyConfigError(f"demo_ratio must be in (0, 1), got {self.demo_ratio}")
        if not 1 <= round(self.batch_size * self.demo_ratio) < self.batch_size:
            raise PolicyConfigError(f"batch_size {self.batch_size} is too small to split at demo_ratio "
                                    f"{self.demo_ratio}")


@register
class RLPD(SAC):
    name = "rlpd"
    config_class = RLPDConfig
    demos = "separate_buffer"
    summary = "RLPD-style G-PAYN: 50/50 demo/online batches, LayerNorm critics, 1 update per env step"

    @property
    def demo_batch_size(self) -> int:
        return round(self.cfg.batch_size * self.cfg.demo_ratio)

    @property
    def online_batch_size(self) -> int:
        return self.cfg.batch_size - self.demo_batch_size
