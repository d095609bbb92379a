"""Loss functions of the compared methods, as pure functions of tensors (no networks, no optimizers).

``sac`` holds the shared critic, actor and temperature losses; ``oerld`` and ``awac`` hold only what those methods
add or replace. Q-values of an ensemble come as (n_critics, B) tensors.
"""

from gpayn_policies.losses import awac, oerld, sac

__all__ = ["awac", "oerld", "sac"]
