"""RLPD (Ball, Smith, Kostrikov, Levine 2023, "Efficient Online RL with Offline Data") with the G-PAYN demos as its
prior data, as published (``ikostrikov/rlpd``, sparse-reward settings): plain SAC, no pre-training, and

- **symmetric sampling**: every batch half demonstrations (a separate buffer, never overwritten), half online rows,
  so the demos keep their weight however much online data arrives (in G-PAYN they fall from 100 % of the samples
  to ~20 % within the CPU budget's 100k steps);
- **an ensemble of 10 LayerNorm critics**; the TD target takes the minimum over a random 2 of them, a fresh pair at
  every gradient step (REDQ's target), and the actor maximises the ensemble *mean*;
- **UTD 20**: 20 critic steps per env step, the actor and the temperature stepping once per 20;
- **no entropy term in the TD target** and target entropy -|A|/2 (RLPD's sparse-reward settings).

The shared recipe is ``methods/prior_data.py``. Deviations, all kept for a controlled comparison with G-PAYN on
the same core: the core's networks (SB3's init, ``hidden_sizes`` 2 x 1024 by default where RLPD's Adroit runs use
3 x 256), its critic loss scale and its log-alpha temperature loss (see ``prior_data.py``), and no 5000 random
warm-up steps (updates start once the agent buffer holds a batch). The CPU budget cannot afford UTD 20 with 10
critics and sets the schedule in ``configs/experiments/*.yaml``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from gpayn_policies.methods import register
from gpayn_policies.methods.prior_data import PriorDataConfig, PriorDataSAC


@dataclass
class RLPDConfig(PriorDataConfig):
    """RLPD's published values are ``PriorDataConfig``'s defaults."""

    method: ClassVar[str] = "rlpd"


@register
class RLPD(PriorDataSAC):
    name = "rlpd"
    config_class = RLPDConfig
    summary = ("RLPD: 50/50 demo/online batches, 10 LayerNorm critics with a random-pair-minimum target, actor on "
               "their mean, 20 critic steps per env step")
