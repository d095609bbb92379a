"""OERLD (Nair et al. 2018) on SAC: a separate demo buffer and a Q-filtered behaviour-cloning term in the actor loss.

As in the reference's SAC port, each update samples ``demo_batch`` demo rows (s_D, a_D) next to the 256 online rows:

- mask_b = [min_i Q_i(s_D, a_D) > min_i Q_i(s_D, pi(s_D))]: clone only where the critic still prefers the demo
  action (``q_demo`` from the critic *before* this update's critic step, ``q_pi`` after it);
- bc = mean over (demo rows x action dims) of (mask * (pi(s_D) - a_D))^2: masked rows count as zeros;
- actor loss = SAC actor loss + bc_weight * bc, with bc_weight = 1 / lr in the reference.

pi(s_D) is the stochastic reparameterised sample the SAC actor loss uses; a_D is in scaled [-1, 1] units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from torch import Tensor

from gpayn_policies.buffer import Batch
from gpayn_policies.config import SACConfig
from gpayn_policies.errors import PolicyConfigError
from gpayn_policies.methods import register
from gpayn_policies.methods.base import into_separate_buffer
from gpayn_policies.methods.sac import SAC
from gpayn_policies.methods.sac import actor_loss as sac_actor_loss
from gpayn_policies.networks import PolicySample


def q_filter(q_demo: Tensor, q_pi: Tensor) -> Tensor:
    """Bool mask (B_D,): the ensemble minimum prefers the demo action over the policy action (no gradient)."""
    return q_demo.detach().min(dim=0).values > q_pi.detach().min(dim=0).values


def filtered_bc_loss(pi_action: Tensor, demo_action: Tensor, mask: Tensor) -> Tensor:
    """mean over all B_D x A elements of (mask * (pi_action - demo_action))^2; gradients reach ``pi_action``."""
    keep = mask.to(pi_action.dtype).unsqueeze(-1)
    return (keep * (pi_action - demo_action)).square().mean()


def actor_loss(sac_loss: Tensor, bc_loss: Tensor, bc_weight: float) -> Tensor:
    """The OERLD actor objective: SAC actor loss + bc_weight * Q-filtered BC loss."""
    return sac_loss + bc_weight * bc_loss


@dataclass
class OERLDConfig(SACConfig):
    method: ClassVar[str] = "oerld"

    demo_batch: int = 32
    """Demo rows added to every batch (reference: ceil(256 / 8))."""
    bc_weight: float | None = None
    """Weight of the Q-filtered BC loss; None means 1 / actor_lr (the reference divides the BC loss by the lr)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        self._check_positive("demo_batch", integer=True)
        if self.bc_weight is None:
            self.bc_weight = 1.0 / self.actor_lr
        elif not (math.isfinite(self.bc_weight) and self.bc_weight >= 0):
            raise PolicyConfigError(f"bc_weight must be a finite number >= 0 or None (= 1 / actor_lr), "
                                    f"got {self.bc_weight}")


@register
class OERLD(SAC):
    name = "oerld"
    config_class = OERLDConfig
    demos = "separate_buffer"
    place_demos = into_separate_buffer
    summary = "SAC + a separate demo buffer and a Q-filtered BC loss"

    @property
    def demo_batch_size(self) -> int:
        return self.cfg.demo_batch

    def actor_objective(self, policy: PolicySample, q_data: Tensor, q_pi: Tensor, alpha: Tensor, batch: Batch,
                        n_demo: int) -> tuple[Tensor, dict[str, Tensor]]:
        sac = sac_actor_loss(policy.log_prob, q_pi, alpha)
        demo = slice(len(batch) - n_demo, len(batch))
        mask = q_filter(q_data[:, demo], q_pi[:, demo])
        bc = filtered_bc_loss(policy.action[demo], batch.action[demo], mask)
        metrics = {"sac_actor_loss": sac.detach(), "bc_loss": bc.detach(), "q_filter_rate": mask.float().mean()}
        return actor_loss(sac, bc, self.cfg.bc_weight), metrics
