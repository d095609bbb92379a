"""OERLD's addition to the SAC actor loss: behaviour cloning on demo rows, gated by a Q-filter (Nair et al. 2018).

As in the reference SAC port, for the demo rows (s_D, a_D) of each batch:

- mask_b = [min_i Q_i(s_D, a_D) > min_i Q_i(s_D, pi(s_D))]: keep cloning only where the critic still prefers the
  demo action (``q_demo`` comes from the critic *before* this update's critic step, ``q_pi`` after it);
- bc = mean over (demo rows x action dims) of (mask * (pi(s_D) - a_D))^2: masked rows count as zeros;
- actor loss = SAC actor loss + bc_weight * bc, with bc_weight = 1 / lr in the reference.

pi(s_D) is the stochastic reparameterised sample the SAC actor loss uses, and a_D is in scaled [-1, 1] units.
"""

from __future__ import annotations

from torch import Tensor


def q_filter(q_demo: Tensor, q_pi: Tensor) -> Tensor:
    """Bool mask (B_D,): the ensemble minimum prefers the demo action over the policy action (no gradient)."""
    return q_demo.detach().min(dim=0).values > q_pi.detach().min(dim=0).values


def filtered_bc_loss(pi_action: Tensor, demo_action: Tensor, mask: Tensor) -> Tensor:
    """mean over all B_D x A elements of (mask * (pi_action - demo_action))^2; gradients reach ``pi_action``."""
    keep = mask.to(pi_action.dtype).unsqueeze(-1)
    return (keep * (pi_action - demo_action)).square().mean()


def actor_loss(sac_actor_loss: Tensor, bc_loss: Tensor, bc_weight: float) -> Tensor:
    """The OERLD actor objective: SAC actor loss + bc_weight * Q-filtered BC loss."""
    return sac_actor_loss + bc_weight * bc_loss
