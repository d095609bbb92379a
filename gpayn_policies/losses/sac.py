"""Soft Actor-Critic losses (Haarnoja et al. 2018), in the form of the reference's SB3 SAC.

- critic target  y = r + gamma * (1 - terminated) * (min_i Qbar_i(s', a') - alpha * log pi(a'|s')),  a' ~ pi(.|s')
- critic loss    0.5 * sum_i mean_b (Q_i(s, a) - y)^2
- actor loss     mean_b (alpha * log pi(a~|s) - min_i Q_i(s, a~)),  a~ ~ pi(.|s) reparameterised
- alpha loss     -mean_b log(alpha) * (log pi(a~|s) + target_entropy)   (SB3 differentiates log alpha, not alpha)

Only ``terminated`` stops bootstrapping: a transition cut by a time limit (``truncated``) still bootstraps from s'.
"""

from __future__ import annotations

from torch import Tensor


def critic_target(
    reward: Tensor,
    terminated: Tensor,
    next_q: Tensor,
    next_log_prob: Tensor,
    alpha: Tensor | float,
    gamma: float,
) -> Tensor:
    """TD target (B,) from rewards (B,), terminal flags (B,), target-critic values (n_critics, B) at (s', a') and
    log pi(a'|s') (B,). Call it under ``torch.no_grad()``; ``alpha=0`` gives the entropy-free target."""
    soft_next_value = next_q.min(dim=0).values - alpha * next_log_prob
    return reward + gamma * (1.0 - terminated.to(reward.dtype)) * soft_next_value


def critic_loss(q: Tensor, target: Tensor) -> Tensor:
    """0.5 * sum over critics of the mean squared TD error; ``q`` is (n_critics, B), ``target`` (B,)."""
    return 0.5 * (q - target).square().mean(dim=1).sum()


def actor_loss(log_prob: Tensor, q_pi: Tensor, alpha: Tensor | float) -> Tensor:
    """mean(alpha * log pi(a~|s) - min_i Q_i(s, a~)); ``q_pi`` (n_critics, B) must carry gradients to a~ only."""
    return (alpha * log_prob - q_pi.min(dim=0).values).mean()


def alpha_loss(log_alpha: Tensor, log_prob: Tensor, target_entropy: float) -> Tensor:
    """-mean(log_alpha * (log pi + target_entropy)): lowers alpha when the policy entropy exceeds the target."""
    return -(log_alpha * (log_prob.detach() + target_entropy)).mean()
