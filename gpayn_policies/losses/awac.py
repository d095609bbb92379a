"""AWAC actor loss (Nair et al. 2020), as in d3rlpy's AWAC that the reference used.

- advantage A_b = min_i Q_i(s_b, a_b) - min_i Q_i(s_b, a'_b),  a'_b ~ pi(.|s_b) (one sample, no gradient)
- weights   w = B * softmax(A / lambda) over the batch (mean weight 1, no clipping)
- loss      -mean_b w_b * log pi(a_b | s_b)  (d3rlpy sums over the batch; the mean only rescales the gradient)

The critic is trained with the SAC target without the entropy bonus (``sac.critic_target(..., alpha=0)``); the
reference's d3rlpy 1.1.1 used a temperature of 1e-20 there, i.e. zero in float32.
"""

from __future__ import annotations

import torch
from torch import Tensor


def advantage(q_data: Tensor, q_pi: Tensor) -> Tensor:
    """A = min_i Q_i(s, a) - min_i Q_i(s, a'); both (n_critics, B), result (B,) without gradient."""
    return (q_data.min(dim=0).values - q_pi.min(dim=0).values).detach()


def advantage_weights(adv: Tensor, lam: float) -> Tensor:
    """B * softmax(A / lambda): exp(A / lambda) normalised over the batch, scaled to mean 1."""
    return adv.shape[0] * torch.softmax(adv / lam, dim=0)


def actor_loss(log_prob: Tensor, weights: Tensor) -> Tensor:
    """-mean(w * log pi(a|s)) with the weights treated as constants."""
    return -(weights.detach() * log_prob).mean()
