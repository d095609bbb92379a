"""Learning for gpayn: one SAC core and one training loop; SAC, G-PAYN, OERLD and AWAC (and, beyond the paper, RLPD
and IBRL) are registered methods (``gpayn_policies.methods``) that differ in where demonstrations go, their update
schedule and their loss."""

from gpayn_policies import methods
from gpayn_policies.agent import SACAgent, UpdateMetrics
from gpayn_policies.buffer import Batch, ReplayBuffer
from gpayn_policies.config import SACConfig
from gpayn_policies.errors import NonFiniteLossError, PolicyConfigError, ReplayBufferError

__all__ = [
    "Batch",
    "NonFiniteLossError",
    "PolicyConfigError",
    "ReplayBuffer",
    "ReplayBufferError",
    "SACAgent",
    "SACConfig",
    "UpdateMetrics",
    "methods",
]
