"""What RLPD (Ball et al. 2023) and IBRL (Hu et al. 2023) share on the SAC core: an ensemble of LayerNorm critics
whose TD target takes the minimum over a random subset, symmetric demo/online batches, and more critic steps than
actor steps. ``methods/rlpd.py`` is this recipe as published; ``methods/ibrl.py`` adds its BC proposals.

- batches         every batch is ``demo_ratio`` demonstrations from a separate buffer that is never overwritten and
                  the rest online rows (RLPD's "symmetric sampling", 0.5), however much online data arrives;
- critic target   y = r + gamma^k (1 - terminated) * min_{i in S} Qbar_i(s', a'),  a' ~ pi(.|s') (IBRL: the better
                  of two proposals), S a random ``target_subset``-member subset of the ``n_critics`` target critics,
                  drawn afresh at every gradient step from the agent's generator (so runs and resumes repeat); no
                  entropy term (``backup_entropy`` False: RLPD's setting for sparse rewards);
- critic loss     the core's 0.5 * sum_i mean_b (Q_i(s, a) - y)^2 (RLPD averages over the members instead: a
                  constant factor, which Adam's steps do not see up to its epsilon);
- actor loss      mean_b (alpha log pi(a~|s) - Qhat(s, a~)): Qhat the ensemble mean (RLPD) or minimum (IBRL);
- alpha loss      the core's (SB3's, on log alpha; RLPD differentiates alpha itself), so that the temperature
                  follows the same rule as in the G-PAYN runs it is compared with.

One gradient step (``update``) is one critic step; every ``actor_update_interval``-th is also an actor and temperature
step (RLPD's ``utd_ratio`` critic steps per actor step, REDQ's schedule). ``train_freq`` 1 with ``gradient_steps`` =
``actor_update_interval`` = G is RLPD's update-to-data ratio G (published: 20); the Polyak step follows every
critic step, as there.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import torch
from torch import Tensor

from gpayn_policies.buffer import Batch
from gpayn_policies.config import SACConfig
from gpayn_policies.errors import PolicyConfigError
from gpayn_policies.methods.base import Method, into_separate_buffer
from gpayn_policies.methods.sac import actor_loss, alpha_loss, bootstrap_discount, critic_loss, critic_target

if TYPE_CHECKING:
    from gpayn_policies.agent import SACAgent

ActorQ = Literal["mean", "min"]


@dataclass
class PriorDataConfig(SACConfig):
    """The shared fields, with RLPD's published values (``ikostrikov/rlpd`` ``configs/rlpd_config.py``, Adroit /
    antmaze sparse-reward settings) as defaults."""

    n_critics: int = 10
    """Critics in the ensemble (RLPD ``num_qs``)."""
    target_subset: int = 2
    """Critics in the random subset whose minimum the TD target takes, drawn per gradient step (RLPD
    ``num_min_qs``); ``n_critics`` takes the minimum over all."""
    critic_layer_norm: bool = True
    """LayerNorm in every critic hidden layer (RLPD ``critic_layer_norm``)."""
    demo_ratio: float = 0.5
    """Share of every batch drawn from the demonstrations (RLPD ``offline_ratio``: 0.5, "symmetric sampling")."""
    train_freq: int = 1
    gradient_steps: int = 20
    """Critic steps per env step (RLPD ``utd_ratio`` 20)."""
    actor_update_interval: int = 20
    """Gradient steps per actor and temperature step: the last of every group (RLPD: one actor step per
    ``utd_ratio`` critic steps)."""
    actor_q: ActorQ = "mean"
    """How the actor loss reduces the ensemble's Q(s, a~): "mean" (RLPD) or "min" (SAC, IBRL)."""
    backup_entropy: bool = False
    """RLPD's setting for the sparse-reward tasks (Adroit, antmaze); its locomotion runs back it up."""
    target_entropy: float | None = -7.5
    """-|A| / 2 for the 15-D iCub action, as RLPD."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if isinstance(self.demo_ratio, bool) or not isinstance(self.demo_ratio, int | float) or not (
                0.0 < self.demo_ratio < 1.0):
            raise PolicyConfigError(f"demo_ratio must be in (0, 1), got {self.demo_ratio!r}; RLPD uses 0.5")
        if not 1 <= round(self.batch_size * self.demo_ratio) < self.batch_size:
            raise PolicyConfigError(f"batch_size {self.batch_size} is too small to split at demo_ratio "
                                    f"{self.demo_ratio}")
        for name in ("target_subset", "actor_update_interval"):
            self._check_positive(name, integer=True)
        if self.target_subset > self.n_critics:
            raise PolicyConfigError(f"target_subset {self.target_subset} must be at most n_critics "
                                    f"{self.n_critics}; RLPD takes the minimum over 2 of 10")
        self._check_choice("actor_q", self.actor_q, ActorQ)


class PriorDataSAC(Method):
    """The shared update; subclasses register with their config (and IBRL adds proposals via ``next_actions``)."""

    config_class = PriorDataConfig
    demos = "separate_buffer"
    place_demos = into_separate_buffer

    @property
    def demo_batch_size(self) -> int:
        return round(self.cfg.batch_size * self.cfg.demo_ratio)

    @property
    def online_batch_size(self) -> int:
        return self.cfg.batch_size - self.demo_batch_size

    def describe(self) -> str:
        cfg = self.cfg
        every = cfg.actor_update_interval
        text = super().describe()
        text += (f"; actor and temperature every {every} gradient steps" if every > 1 else "")
        return (f"{text}; {self.demo_batch_size} demo + {self.online_batch_size} online rows per batch; "
                f"{cfg.n_critics} {'LayerNorm ' if cfg.critic_layer_norm else ''}critics, TD target min over a "
                f"random {cfg.target_subset}")

    # --- the TD target ----------------------------------------------------------------------------------------------
    def draw_members(self, agent: SACAgent) -> Tensor | None:
        """The target critics of this step: ``target_subset`` distinct members in random order from the agent's
        generator, or None (all) when the subset is the whole ensemble."""
        if self.cfg.target_subset == self.cfg.n_critics:
            return None
        return torch.randperm(self.cfg.n_critics, generator=agent.generator, device=agent.device)[
            : self.cfg.target_subset]

    def next_actions(self, agent: SACAgent, next_obs: Tensor) -> tuple[Tensor, Tensor]:
        """Candidate next actions (K, B, A) and log pi of the first, the policy's sample (B,). RLPD: K = 1."""
        sample = agent.actor.sample(next_obs, agent.generator)
        return sample.action.unsqueeze(0), sample.log_prob

    def td_target(self, agent: SACAgent, batch: Batch) -> tuple[Tensor, dict[str, Tensor]]:
        """y (B,) of the module docstring (call under no_grad) and metrics; of K candidate next actions the one with
        the highest subset minimum is bootstrapped (``choice`` (B,): its index)."""
        members = self.draw_members(agent)
        candidates, log_prob = self.next_actions(agent, batch.next_obs)
        next_q = agent.critic_target(batch.next_obs, candidates, members=members)  # (M, K, B)
        choice = next_q.min(dim=0).values.argmax(dim=0)
        chosen = next_q.gather(1, choice.expand(next_q.shape[0], 1, -1)).squeeze(1)  # (M, B)
        alpha = agent.alpha_value() if self.cfg.backup_entropy else 0.0
        target = critic_target(batch.reward, batch.terminated, chosen, log_prob, alpha,
                               bootstrap_discount(batch, self.cfg.gamma))
        return target, self.target_metrics(choice)

    def target_metrics(self, choice: Tensor) -> dict[str, Tensor]:
        return {}

    # --- the update -------------------------------------------------------------------------------------------------
    def update(self, agent: SACAgent, batch: Batch, demo_batch: Batch | None) -> dict[str, Tensor]:
        if demo_batch is None:
            raise PolicyConfigError(f"method {self.name!r} needs a demo_batch of {self.demo_batch_size} rows")
        batch = batch.cat(demo_batch)  # online rows first, then the demos
        with agent.no_grad():
            target, metrics = self.td_target(agent, batch)
        if (agent.num_updates + 1) % self.cfg.actor_update_interval:
            q = agent.critic(batch.obs, batch.action)
            loss_q = critic_loss(q, target)
            agent.critic_step(loss_q)
            q_data = q.detach()
            return metrics | {"critic_loss": loss_q.detach(), "q_mean": q_data.mean(), "target_mean": target.mean()}
        policy = agent.actor.sample(batch.obs, agent.generator)
        alpha = agent.alpha_value()  # the value before this update's alpha step, as in SB3 (and RLPD's order)
        metrics |= {"alpha": alpha, "entropy": -policy.log_prob.detach().mean()}
        if self.cfg.learn_alpha:
            metrics["alpha_loss"] = agent.alpha_step(alpha_loss(agent.log_alpha, policy.log_prob,
                                                                agent.target_entropy))
        q = agent.critic_forward(batch)
        loss_q = critic_loss(q.q, target)
        q_data, q_pi = q.q.detach(), agent.critic_step_and_score(q, loss_q, policy.action)
        q_hat = q_pi.mean(dim=0, keepdim=True) if self.cfg.actor_q == "mean" else q_pi
        loss_pi = actor_loss(policy.log_prob, q_hat, alpha)
        agent.actor_update(loss_pi, loss_q)
        return metrics | {"critic_loss": loss_q.detach(), "q_mean": q_data.mean(), "target_mean": target.mean(),
                          "actor_loss": loss_pi.detach()}
