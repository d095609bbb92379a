"""AWAC (Nair et al. 2020) as in the d3rlpy 1.1.1 AWAC the reference used: offline pre-training on the demos, then
online training with the dataset seeding the agent buffer and one gradient step per env step.

- critic target  the SAC target without the entropy bonus (d3rlpy 1.1.1: temperature 1e-20, i.e. 0 in float32)
- advantage      A_b = min_i Q_i(s_b, a_b) - min_i Q_i(s_b, a'_b),  a'_b ~ pi(.|s_b) (one sample, no gradient)
- weights        w = B * softmax(A / lambda) over the batch (mean weight 1, no clipping)
- actor loss     -sum_b w_b * log pi(a_b | s_b): d3rlpy *sums* over the batch; with Adam's coupled weight decay
                 (1e-4) that sum sets how strong the decay is relative to the loss, so it is kept.

Deviation: the actor is the shared squashed Gaussian (d3rlpy's is a non-squashed Gaussian around tanh(mu)), so
buffer actions are scored through atanh; saturated actions (the scripted lift's +1) are clipped to
+-``networks.ATANH_CLIP`` first, where the density is finite.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import torch
from torch import Tensor

from gpayn_policies.buffer import Batch
from gpayn_policies.config import SACConfig
from gpayn_policies.errors import PolicyConfigError
from gpayn_policies.methods import register
from gpayn_policies.methods.base import Method, into_agent_buffer
from gpayn_policies.methods.sac import bootstrap_discount, critic_loss, critic_target

if TYPE_CHECKING:
    from gpayn_policies.agent import SACAgent


def advantage(q_data: Tensor, q_pi: Tensor) -> Tensor:
    """A = min_i Q_i(s, a) - min_i Q_i(s, a'); both (n_critics, B), result (B,) without gradient."""
    return (q_data.min(dim=0).values - q_pi.min(dim=0).values).detach()


def advantage_weights(adv: Tensor, lam: float) -> Tensor:
    """B * softmax(A / lambda): exp(A / lambda) normalised over the batch, scaled to mean 1."""
    return adv.shape[0] * torch.softmax(adv / lam, dim=0)


def actor_loss(log_prob: Tensor, weights: Tensor) -> Tensor:
    """-sum(w * log pi(a|s)) with the weights treated as constants (d3rlpy's batch sum)."""
    return -(weights.detach() * log_prob).sum()


@dataclass
class AWACConfig(SACConfig):
    method: ClassVar[str] = "awac"

    train_freq: int = 1
    """AWAC online: one gradient step per environment step (reference: d3rlpy ``fit_online`` defaults)."""
    lam: float = 0.3
    """Temperature lambda of the advantage weights softmax(A / lambda) (reference: 0.3)."""
    offline_updates: int = 25_000
    """Gradient steps on the demonstrations before online training starts (reference: 25k; the core's lever)."""
    actor_weight_decay: float = 1e-4
    """Adam weight decay of the actor (d3rlpy 1.1.1 default used by the reference)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        self._check_positive("lam")
        if self.actor_weight_decay < 0:
            raise PolicyConfigError(f"actor_weight_decay must be >= 0, got {self.actor_weight_decay}")


@register
class AWAC(Method):
    name = "awac"
    config_class = AWACConfig
    demos = "agent_buffer"
    place_demos = into_agent_buffer
    demos_in_agent_buffer = True
    summary = "AWAC: offline pre-training on the demos, then online with an advantage-weighted actor"

    @property
    def actor_weight_decay(self) -> float:
        return self.cfg.actor_weight_decay

    def update(self, agent: SACAgent, batch: Batch, demo_batch: Batch | None) -> dict[str, Tensor]:
        if demo_batch is not None:
            raise PolicyConfigError("method 'awac' takes no demo_batch; its demos are in the agent buffer")
        with agent.no_grad():
            next_action = agent.actor.sample(batch.next_obs, agent.generator)
            next_q = agent.critic_target(batch.next_obs, next_action.action)
            target = critic_target(batch.reward, batch.terminated, next_q, next_action.log_prob, 0.0,
                                   bootstrap_discount(batch, self.cfg.gamma))
            pi_action = agent.actor.sample(batch.obs, agent.generator).action
        # score the buffer actions and a policy sample with the same critic (the updated one in d3rlpy's order)
        forward = agent.critic_forward(batch)
        loss_q = critic_loss(forward.q, target)
        q_data = forward.q.detach()
        q = agent.critic_step_and_score(forward, loss_q, torch.stack([batch.action, pi_action]))
        weights = advantage_weights(advantage(q[:, 0], q[:, 1]), self.cfg.lam)
        log_prob = agent.actor.log_prob(batch.obs, batch.action)
        loss_pi = actor_loss(log_prob, weights)
        agent.actor_update(loss_pi, loss_q)
        return {"critic_loss": loss_q.detach(), "q_mean": q_data.mean(), "actor_loss": loss_pi.detach(),
                "awac_weight_max": weights.max(), "log_prob_data": log_prob.detach().mean()}
