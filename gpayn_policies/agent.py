"""``SACAgent``: networks, target critic, optimizers and temperature shared by every method, and the steps they take.

A method (``gpayn_policies.methods``) owns its update: it computes its losses and composes one gradient step from
the agent's pieces: ``alpha_step``, ``critic_forward`` (Q(s, a) with gradients) then ``critic_step_and_score``
(the critic's Adam step on the method's loss, and the scoring of other actions) and ``actor_update`` (actor Adam
step, then the deferred critic step in the pre-update-critic order); ``update`` adds the Polyak step of the target
critic and the finite-loss check. This class is the only place where an optimizer steps.

The agent does not choose its method: the run builds the method once from its config (``methods.for_config``) and
hands it over; an agent made from a bare config (tests, a loaded checkpoint) gets the method of that config.

A method may add a BC actor (IBRL: ``bc_actor``, trained by ``pretrain`` before online training, then frozen) and
its own acting policy (``acting_policy``: what the loop and evaluation act with, ``Method.acting_module``).

With ``cfg.actor_uses_updated_critic=False`` the actor sees the critic from before this update's critic step (the
softlearning / rlkit order), and the critic steps after the actor's backward pass; this saves one observation
projection per update. Speed: the twin critic runs as one batched matmul per layer, the actor loss back-propagates
through the critic without building critic weight gradients, Adam uses the fused kernels, and metrics stay tensors
until read.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import torch
from torch import Tensor

from gpayn_policies.buffer import Batch
from gpayn_policies.config import SACConfig
from gpayn_policies.errors import NonFiniteLossError
from gpayn_policies.networks import MATMUL_DTYPES, SquashedGaussianActor, TwinCritic, resolve_precision

if TYPE_CHECKING:
    from gpayn_policies.methods import Method

Policy = torch.nn.Module
"""An acting policy: any module with ``act(obs, deterministic, generator)`` (the actor, or e.g. IBRL's proposals)."""


class UpdateMetrics(Mapping[str, float]):
    """Scalar metrics of one update, kept as 0-d tensors and converted to floats (one host sync) on first read."""

    def __init__(self, tensors: dict[str, Tensor]) -> None:
        self._tensors = tensors
        self._floats: dict[str, float] | None = None

    def _values(self) -> dict[str, float]:
        if self._floats is None:
            values = torch.stack([t.detach().float() for t in self._tensors.values()]).tolist()
            self._floats = dict(zip(self._tensors, values, strict=True))
        return self._floats

    def __getitem__(self, key: str) -> float:
        return self._values()[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._tensors)

    def __len__(self) -> int:
        return len(self._tensors)

    def tensors(self) -> dict[str, Tensor]:
        """The raw 0-d tensors (no sync)."""
        return dict(self._tensors)

    def __repr__(self) -> str:
        return f"UpdateMetrics({self._values()})"


def _adam(params: list[Tensor], lr: float, device: torch.device, weight_decay: float = 0.0) -> torch.optim.Adam:
    fused = device.type in ("cpu", "cuda")
    return torch.optim.Adam(params, lr=lr, weight_decay=weight_decay, fused=fused)


@torch.no_grad()
def _polyak(average: torch.nn.Module, online: torch.nn.Module, tau: float) -> None:
    """average <- (1 - tau) * average + tau * online, parameter by parameter (the target critic, the averaged actor)."""
    for a, o in zip(average.parameters(), online.parameters(), strict=True):
        a.lerp_(o, tau)


@dataclass(frozen=True)
class CriticForward:
    """Q(s, a) of a batch's own actions with gradients (n_critics, B), and what scoring other actions at the same
    states needs: the observations, and in the pre-update-critic order the critic's observation projection."""

    obs: Tensor
    q: Tensor
    features: Tensor | None


class SACAgent:
    """Actor, twin critic (+ target), log(alpha) and their Adam optimizers; ``cfg`` is a method's config and
    ``method`` the method that updates them (default: ``cfg``'s own, ``methods.for_config``)."""

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        cfg: SACConfig,
        device: torch.device | str = "cpu",
        seed: int = 0,
        method: Method | None = None,
    ) -> None:
        if method is None:
            from gpayn_policies.methods import for_config

            method = for_config(cfg)
        elif method.cfg is not cfg:
            raise ValueError(f"the agent's config must be its method's: {type(cfg).__name__} is not "
                             f"{method.name!r}'s config object")
        self.cfg = cfg
        self.method = method
        """The method whose update ``update`` runs (the run's own, not a copy)."""
        self.obs_dim = obs_dim
        self.action_dim = action_dim
        self.device = torch.device(device)
        init_rng = torch.Generator().manual_seed(seed)
        self.generator = torch.Generator(self.device).manual_seed(seed + 1)
        """Drives every policy sample of ``update`` and ``act``."""

        self.matmul_precision = resolve_precision(cfg.matmul_precision, self.device)
        """The precision the networks compute in (``auto`` resolved for this device)."""
        matmul_dtype = MATMUL_DTYPES[self.matmul_precision]
        self.actor = SquashedGaussianActor(
            obs_dim, action_dim, cfg.hidden_sizes, cfg.log_std_min, cfg.log_std_max, generator=init_rng,
            matmul_dtype=matmul_dtype,
        ).to(self.device)
        self.critic = TwinCritic(
            obs_dim, action_dim, cfg.hidden_sizes, cfg.n_critics, generator=init_rng, matmul_dtype=matmul_dtype,
            layer_norm=cfg.critic_layer_norm,
        ).to(self.device)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.actor_ema = copy.deepcopy(self.actor).requires_grad_(False) if cfg.actor_ema_tau > 0 else None
        """The averaged actor (``cfg.actor_ema_tau``), or None."""
        self.bc_actor = self.method.make_bc_actor(obs_dim, action_dim, init_rng, matmul_dtype)
        """The method's behaviour-cloned actor (IBRL), or None."""
        if self.bc_actor is not None:
            self.bc_actor.to(self.device)
            self.bc_optimizer = _adam(list(self.bc_actor.parameters()), self.method.bc_lr, self.device)
        self.acting_policy: Policy = self.method.acting_module(self, self.actor)
        """What the training loop acts with (the learner keeps an acting copy of it): the actor for most methods."""
        self._evaluation_policy: Policy = self.method.acting_module(
            self, self.actor_ema if self.actor_ema is not None else self.actor)

        self.log_alpha = torch.tensor(math.log(cfg.initial_alpha), device=self.device, requires_grad=True)
        self.target_entropy = cfg.resolved_target_entropy(action_dim)
        self.actor_optimizer = _adam(list(self.actor.parameters()), cfg.actor_lr, self.device,
                                     self.method.actor_weight_decay)
        self.critic_optimizer = _adam(list(self.critic.parameters()), cfg.critic_lr, self.device)
        self.alpha_optimizer = _adam([self.log_alpha], cfg.alpha_lr, self.device)
        self.num_updates = 0

    # --- acting ---------------------------------------------------------------------------------------------------
    @property
    def alpha(self) -> float:
        return float(self.log_alpha.detach().exp())

    @property
    def policy_actor(self) -> Policy:
        """The policy evaluation and deployment act with: built around the averaged actor when configured, else the
        online one (the actor itself for every method without its own acting rule)."""
        return self._evaluation_policy

    @torch.inference_mode()
    def act(self, obs: Tensor, deterministic: bool = False, *, actor: Policy | None = None,
            generator: torch.Generator | None = None) -> Tensor:
        """Action(s) in [-1, 1]^A for obs (D,) or (B, D): tanh(mu) if ``deterministic`` else a policy sample.

        The sample skips the log-prob (acting needs none), which halves the cost of a batch-1 call; it draws the same
        noise from ``generator`` (default ``self.generator``) as ``actor.sample`` would. ``actor`` replaces
        ``self.acting_policy`` (the training loop acts with a copy while the learner updates the original); a
        method's own policy (IBRL) decides the action by its rule.
        """
        obs = torch.as_tensor(obs, dtype=torch.float32, device=self.device)
        batched = obs.unsqueeze(0) if obs.ndim == 1 else obs
        policy = actor if actor is not None else self.acting_policy
        action = policy.act(batched, deterministic, generator or self.generator)
        return action[0] if obs.ndim == 1 else action

    # --- learning -------------------------------------------------------------------------------------------------
    def pretrain(self, batch: Batch) -> UpdateMetrics:
        """One pretraining step of the method on demo rows (IBRL: a BC step of ``bc_actor``); returns metrics."""
        return UpdateMetrics(self.method.pretrain(self, batch))

    def update(self, batch: Batch, demo_batch: Batch | None = None) -> UpdateMetrics:
        """One gradient step of the method on ``batch`` (+ ``demo_batch`` rows for OERLD); returns metrics."""
        metrics = self.method.update(self, batch, demo_batch)
        self.num_updates += 1
        if self.num_updates % self.cfg.target_update_interval == 0:
            self.polyak_update(self.cfg.tau)
        if self.actor_ema is not None:
            _polyak(self.actor_ema, self.actor, self.cfg.actor_ema_tau)
        if self.cfg.check_finite:
            self._check_finite(metrics)
        return UpdateMetrics(metrics)

    # --- pieces the methods compose -------------------------------------------------------------------------------
    no_grad = staticmethod(torch.no_grad)

    def alpha_value(self) -> Tensor:
        """exp(log alpha) as a constant (0-d tensor)."""
        return self.log_alpha.detach().exp()

    def alpha_step(self, loss: Tensor) -> Tensor:
        """One Adam step on log(alpha); returns the detached loss."""
        self._step(self.alpha_optimizer, loss)
        return loss.detach()

    def critic_forward(self, batch: Batch) -> CriticForward:
        """Q(s, a) of ``batch`` with gradients, for the method's critic loss; then ``critic_step_and_score``.

        In the pre-update-critic order (``actor_uses_updated_critic`` False) the observation projection of the
        critic's first layer is kept, so that scoring the actor's actions shares it.
        """
        if self.cfg.actor_uses_updated_critic:
            return CriticForward(batch.obs, self.critic(batch.obs, batch.action), None)
        features = self.critic.obs_features(batch.obs)
        return CriticForward(batch.obs, self.critic.q_from_features(features, batch.action), features)

    def critic_step_and_score(self, forward: CriticForward, loss: Tensor, actions: Tensor) -> Tensor:
        """Step the critic on the method's ``loss`` of ``forward`` and return Q(s, ``actions``).

        ``actions`` is (B, A) or (K, B, A); its Q-values carry gradients to ``actions`` only. With
        ``actor_uses_updated_critic`` (SB3 / d3rlpy order) the critic steps here and ``actions`` are scored by the
        stepped critic. Otherwise they are scored by the pre-step critic, and ``actor_update`` steps the critic on
        ``loss`` after the actor's backward pass.
        """
        if forward.features is None:
            self._step(self.critic_optimizer, loss)
            return self.critic(forward.obs, actions, detach_params=True)
        return self.critic.q_from_features(forward.features.detach(), actions, detach_params=True)

    def critic_step(self, loss: Tensor) -> None:
        """A critic-only Adam step on the method's loss of ``critic(obs, action)`` (no actor step follows: RLPD's
        critic steps between actor steps)."""
        self._step(self.critic_optimizer, loss)

    def bc_step(self, loss: Tensor) -> None:
        """One Adam step on the BC actor."""
        self._step(self.bc_optimizer, loss)

    def actor_update(self, actor_loss: Tensor, critic_loss: Tensor) -> None:
        """One Adam step on the actor (then on the critic, when its step was deferred by ``critic_step_and_score``)."""
        self._step(self.actor_optimizer, actor_loss)
        if not self.cfg.actor_uses_updated_critic:
            self._step(self.critic_optimizer, critic_loss)

    @staticmethod
    def _step(optimizer: torch.optim.Optimizer, loss: Tensor) -> None:
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()

    def polyak_update(self, tau: float) -> None:
        """target <- (1 - tau) * target + tau * online for every critic parameter (tau = 1 copies)."""
        _polyak(self.critic_target, self.critic, tau)

    def _check_finite(self, metrics: dict[str, Tensor]) -> None:
        losses = {k: v for k, v in metrics.items() if k.endswith("loss")}
        if not bool(torch.isfinite(torch.stack(list(losses.values()))).all()):
            raise NonFiniteLossError({k: float(v) for k, v in losses.items()}, self.num_updates)

    # --- persistence ------------------------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, object]:
        """Everything an exact resume needs (networks, optimizers, temperature, counters, sampling RNG).

        Like ``torch`` state dicts, the tensors are references to the live state: save (or deep-copy) before updating.
        A BC actor's optimizer is left out: it trains before the first env step and never after (IBRL freezes it), so
        no checkpoint is ever taken while it trains.
        """
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "critic_target": self.critic_target.state_dict(),
            **({"actor_ema": self.actor_ema.state_dict()} if self.actor_ema is not None else {}),
            **({"bc_actor": self.bc_actor.state_dict()} if self.bc_actor is not None else {}),
            "log_alpha": self.log_alpha.detach().clone(),
            "actor_optimizer": self.actor_optimizer.state_dict(),
            "critic_optimizer": self.critic_optimizer.state_dict(),
            "alpha_optimizer": self.alpha_optimizer.state_dict(),
            "num_updates": self.num_updates,
            "generator": self.generator.get_state(),
        }

    def load_state_dict(self, state: dict[str, object]) -> None:
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.critic_target.load_state_dict(state["critic_target"])
        if self.actor_ema is not None:
            self.actor_ema.load_state_dict(state["actor_ema"])
        if self.bc_actor is not None:
            self.bc_actor.load_state_dict(state["bc_actor"])
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"])
        self.actor_optimizer.load_state_dict(state["actor_optimizer"])
        self.critic_optimizer.load_state_dict(state["critic_optimizer"])
        self.alpha_optimizer.load_state_dict(state["alpha_optimizer"])
        self.num_updates = int(state["num_updates"])
        self.generator.set_state(state["generator"])
