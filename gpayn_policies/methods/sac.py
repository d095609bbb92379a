"""SAC (Haarnoja et al. 2018) in the form of the reference's SB3 SAC: the shared losses and plain SAC (no demos).

- critic target  y = r + gamma * (1 - terminated) * (min_i Qbar_i(s', a') - alpha * log pi(a'|s')),  a' ~ pi(.|s')
- critic loss    0.5 * sum_i mean_b (Q_i(s, a) - y)^2
- actor loss     mean_b (alpha * log pi(a~|s) - min_i Q_i(s, a~)),  a~ ~ pi(.|s) reparameterised
- alpha loss     -mean_b log(alpha) * (log pi(a~|s) + target_entropy)   (SB3 differentiates log alpha, not alpha)

Only ``terminated`` stops bootstrapping: a transition cut by a time limit (``truncated``) still bootstraps from s'.
With ``n_step`` > 1 the buffer sums r over the k <= n steps taken and gamma becomes each row's gamma**k
(``Batch.discount``, ``bootstrap_discount``).
Update order (SB3's ``train``): alpha step, critic step, actor step with the updated critic, Polyak (in the agent).
G-PAYN and OERLD reuse ``SAC.update``; OERLD only overrides ``actor_objective``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from torch import Tensor

from gpayn_policies.buffer import Batch
from gpayn_policies.config import SACConfig
from gpayn_policies.errors import PolicyConfigError
from gpayn_policies.methods import register
from gpayn_policies.methods.base import Method
from gpayn_policies.networks import PolicySample

if TYPE_CHECKING:
    from gpayn_policies.agent import SACAgent


# --- losses (pure functions of tensors; Q-values of an ensemble come as (n_critics, B)) ----------------------------
def critic_target(reward: Tensor, terminated: Tensor, next_q: Tensor, next_log_prob: Tensor, alpha: Tensor | float,
                  gamma: float | Tensor) -> Tensor:
    """TD target (B,) from rewards, terminal flags, target-critic values (n_critics, B) at (s', a') and
    log pi(a'|s'). Call it under ``torch.no_grad()``; ``alpha=0`` gives the entropy-free target; ``gamma`` may be
    per row (B,), as ``bootstrap_discount`` gives for n-step rows."""
    soft_next_value = next_q.min(dim=0).values - alpha * next_log_prob
    return reward + gamma * (1.0 - terminated.to(reward.dtype)) * soft_next_value


def bootstrap_discount(batch: Batch, gamma: float) -> float | Tensor:
    """The discount of the bootstrap term: ``gamma`` for one-step rows, each row's gamma**k for n-step rows."""
    return gamma if batch.discount is None else batch.discount


def critic_loss(q: Tensor, target: Tensor) -> Tensor:
    """0.5 * sum over critics of the mean squared TD error; ``q`` is (n_critics, B), ``target`` (B,)."""
    return 0.5 * (q - target).square().mean(dim=1).sum()


def actor_loss(log_prob: Tensor, q_pi: Tensor, alpha: Tensor | float) -> Tensor:
    """mean(alpha * log pi(a~|s) - min_i Q_i(s, a~)); ``q_pi`` (n_critics, B) must carry gradients to a~ only."""
    return (alpha * log_prob - q_pi.min(dim=0).values).mean()


def alpha_loss(log_alpha: Tensor, log_prob: Tensor, target_entropy: float) -> Tensor:
    """-mean(log_alpha * (log pi + target_entropy)): lowers alpha when the policy entropy exceeds the target."""
    return -(log_alpha * (log_prob.detach() + target_entropy)).mean()


# --- the method -----------------------------------------------------------------------------------------------------
@register
class SAC(Method):
    name = "sac"
    config_class = SACConfig
    demos = "none"
    summary = "SAC from an empty replay buffer"

    def update(self, agent: SACAgent, batch: Batch, demo_batch: Batch | None) -> dict[str, Tensor]:
        n_demo = 0
        if demo_batch is not None:
            if not self.demo_batch_size:
                raise PolicyConfigError(f"method {self.name!r} takes no demo_batch; only 'oerld' samples one")
            batch, n_demo = batch.cat(demo_batch), len(demo_batch)
        elif self.demo_batch_size:
            raise PolicyConfigError(f"method {self.name!r} needs a demo_batch of {self.demo_batch_size} rows")
        policy = agent.actor.sample(batch.obs, agent.generator)
        alpha = agent.alpha_value()  # the value before this update's alpha step, as in SB3
        metrics = {"alpha": alpha, "entropy": -policy.log_prob.detach().mean()}
        if self.cfg.learn_alpha:
            metrics["alpha_loss"] = agent.alpha_step(alpha_loss(agent.log_alpha, policy.log_prob,
                                                                agent.target_entropy))
        with agent.no_grad():
            next_policy = agent.actor.sample(batch.next_obs, agent.generator)
            next_q = agent.critic_target(batch.next_obs, next_policy.action)
            target = critic_target(batch.reward, batch.terminated, next_q, next_policy.log_prob,
                                   alpha if self.cfg.backup_entropy else 0.0, bootstrap_discount(batch, self.cfg.gamma))
        q = agent.critic_forward(batch)
        loss_q = critic_loss(q.q, target)
        q_data, q_pi = q.q.detach(), agent.critic_step_and_score(q, loss_q, policy.action)
        loss_pi, extra = self.actor_objective(policy, q_data, q_pi, alpha, batch, n_demo)
        agent.actor_update(loss_pi, loss_q)
        return metrics | extra | {"critic_loss": loss_q.detach(), "q_mean": q_data.mean(),
                                  "actor_loss": loss_pi.detach()}

    def actor_objective(self, policy: PolicySample, q_data: Tensor, q_pi: Tensor, alpha: Tensor, batch: Batch,
                        n_demo: int) -> tuple[Tensor, dict[str, Tensor]]:
        """The actor loss (and extra metrics); ``q_data`` is Q(s, a) of the batch's actions before the critic step."""
        return actor_loss(policy.log_prob, q_pi, alpha), {}
