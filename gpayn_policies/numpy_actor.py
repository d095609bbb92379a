"""The training loop's actor in NumPy: one small matmul chain per vector step instead of ~15 torch dispatches.

The loop acts on one observation per env. At that size torch's per-op overhead dominates: 0.46 vs 1.56 ms per act
on this 2-core VM while a learner ran beside it (0.06 ms vs ~0.02 ms alone), most of the act time of a CPU run.
``NumpyActor`` reads the weights of a live fp32 acting copy through NumPy views, so the learner's in-place refreshes
(``copy_`` into the copy's parameters) show up without a rebuild. It draws its noise from the same torch generator,
with the same shape, as ``SACAgent.act``: the two differ only by float rounding (~1e-7), and a resumed run draws the
same noise as an uninterrupted one.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from gpayn_policies.networks import MLP, SquashedGaussianActor


class NumpyActor:
    """Samples tanh(mu + sigma * eps) of a CPU fp32 ``SquashedGaussianActor``; ``of`` says when one applies."""

    def __init__(self, actor: SquashedGaussianActor) -> None:
        linears = [m for m in actor.trunk if isinstance(m, nn.Linear)] + [actor.head]
        self._layers = [(m.weight.detach().numpy(), m.bias.detach().numpy()) for m in linears]
        self.action_dim = actor.action_dim
        self._clamp = (actor.log_std_min, actor.log_std_max)

    @staticmethod
    def of(actor: nn.Module) -> NumpyActor | None:
        """A NumPy twin of ``actor`` if it is a plain fp32 CPU Linear/ReLU actor (acting copies are), else None."""
        if not isinstance(actor, SquashedGaussianActor) or not isinstance(actor.trunk, MLP):
            return None
        if actor.trunk.mixed_precision or any(not isinstance(m, nn.Linear | nn.ReLU) for m in actor.trunk):
            return None
        if any(p.device.type != "cpu" or p.dtype != torch.float32 for p in actor.parameters()):
            return None
        return NumpyActor(actor)

    def sample(self, obs: np.ndarray, generator: torch.Generator) -> np.ndarray:
        """Policy samples (N, A) float32 for observations (N, D)."""
        x = np.asarray(obs, dtype=np.float32)
        for weight, bias in self._layers[:-1]:
            x = np.maximum(x @ weight.T + bias, 0.0)
        weight, bias = self._layers[-1]
        out = x @ weight.T + bias
        mu, log_std = out[:, : self.action_dim], np.clip(out[:, self.action_dim:], *self._clamp)
        eps = torch.randn(mu.shape, generator=generator, dtype=torch.float32).numpy()
        return np.tanh(mu + np.exp(log_std) * eps).astype(np.float32, copy=False)
