"""Learning for gpayn: one SAC core that runs SAC, G-PAYN, OERLD and AWAC (they differ only in their losses/data)."""

from gpayn_policies.agent import SACAgent, UpdateMetrics
from gpayn_policies.buffer import Batch, ReplayBuffer
from gpayn_policies.config import SACConfig
from gpayn_policies.errors import NonFiniteLossError, PolicyConfigError, ReplayBufferError
from gpayn_policies.loop import TrainResult, evaluate, train_sac

__all__ = [
    "Batch",
    "NonFiniteLossError",
    "PolicyConfigError",
    "ReplayBuffer",
    "ReplayBufferError",
    "SACAgent",
    "SACConfig",
    "TrainResult",
    "UpdateMetrics",
    "evaluate",
    "train_sac",
]
