"""``SACAgent``: networks, target critic, optimizers and temperature of all four methods; one gradient step each.

One ``update`` is, in the order of the reference's SB3 SAC ``train`` (and d3rlpy AWAC for ``method="awac"``):

1. sample a~ ~ pi(.|s) (kept for the actor loss) and take one Adam step on log(alpha);
2. TD target from the target critic at (s', a'~pi(.|s')); one Adam step on the twin critic;
3. actor loss with the *updated* critic (SAC, + Q-filtered BC for OERLD; advantage-weighted log-likelihood for AWAC);
   one Adam step on the actor;
4. Polyak update of the target critic every ``target_update_interval`` updates.

With ``cfg.actor_uses_updated_critic=False`` step 3 uses the critic from before step 2 (the softlearning / rlkit
order), and the critic steps after the actor's backward pass; this saves one observation projection per update.

G-PAYN's update is SAC's: it differs only in the buffer it samples from. This class is the only place where an
optimizer steps. Speed: the twin critic runs as one batched matmul per layer, the actor loss back-propagates through
the critic without building critic weight gradients, Adam uses the fused kernels, and metrics stay tensors until read.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Iterator, Mapping

import torch
from torch import Tensor

from gpayn_policies.buffer import Batch
from gpayn_policies.config import SACConfig
from gpayn_policies.errors import NonFiniteLossError, PolicyConfigError
from gpayn_policies.losses import awac, oerld, sac
from gpayn_policies.networks import SquashedGaussianActor, TwinCritic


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


class SACAgent:
    """Actor, twin critic (+ target), log(alpha) and their Adam optimizers for ``cfg.method``."""

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        cfg: SACConfig,
        device: torch.device | str = "cpu",
        seed: int = 0,
    ) -> None:
        self.cfg = cfg
        self.obs_dim = obs_dim
        self.action_dim = action_dim
        self.device = torch.device(device)
        init_rng = torch.Generator().manual_seed(seed)
        self.generator = torch.Generator(self.device).manual_seed(seed + 1)
        """Drives every policy sample of ``update`` and ``act``."""

        self.actor = SquashedGaussianActor(
            obs_dim, action_dim, cfg.hidden_sizes, cfg.log_std_min, cfg.log_std_max, generator=init_rng
        ).to(self.device)
        self.critic = TwinCritic(obs_dim, action_dim, cfg.hidden_sizes, cfg.n_critics, generator=init_rng).to(
            self.device
        )
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)

        self.log_alpha = torch.tensor(math.log(cfg.initial_alpha), device=self.device, requires_grad=True)
        self.target_entropy = cfg.resolved_target_entropy(action_dim)
        actor_decay = cfg.awac_actor_weight_decay if cfg.method == "awac" else 0.0
        self.actor_optimizer = _adam(list(self.actor.parameters()), cfg.actor_lr, self.device, actor_decay)
        self.critic_optimizer = _adam(list(self.critic.parameters()), cfg.critic_lr, self.device)
        self.alpha_optimizer = _adam([self.log_alpha], cfg.alpha_lr, self.device)
        self.num_updates = 0

    # --- acting ---------------------------------------------------------------------------------------------------
    @property
    def alpha(self) -> float:
        return float(self.log_alpha.detach().exp())

    @torch.no_grad()
    def act(self, obs: Tensor, deterministic: bool = False) -> Tensor:
        """Action(s) in [-1, 1]^A for obs (D,) or (B, D): tanh(mu) if ``deterministic`` else a policy sample."""
        obs = torch.as_tensor(obs, dtype=torch.float32, device=self.device)
        batched = obs.unsqueeze(0) if obs.ndim == 1 else obs
        if deterministic:
            action = self.actor.deterministic(batched)
        else:
            action = self.actor.sample(batched, self.generator).action
        return action[0] if obs.ndim == 1 else action

    # --- learning -------------------------------------------------------------------------------------------------
    def update(self, batch: Batch, demo_batch: Batch | None = None) -> UpdateMetrics:
        """One gradient step of ``cfg.method`` on ``batch`` (+ ``demo_batch`` rows for OERLD); returns metrics."""
        method = self.cfg.method
        if method == "oerld" and demo_batch is None:
            raise PolicyConfigError("method 'oerld' needs a demo_batch in every update (cfg.oerld_demo_batch rows)")
        if method != "oerld" and demo_batch is not None:
            raise PolicyConfigError(f"method {method!r} takes no demo_batch; only 'oerld' samples a separate one")

        if method == "awac":
            metrics = self._awac_step(batch)
        elif demo_batch is not None:
            metrics = self._sac_step(batch.cat(demo_batch), n_demo=len(demo_batch))
        else:
            metrics = self._sac_step(batch, n_demo=0)

        self.num_updates += 1
        if self.num_updates % self.cfg.target_update_interval == 0:
            self.polyak_update(self.cfg.tau)
        if self.cfg.check_finite:
            self._check_finite(metrics)
        return UpdateMetrics(metrics)

    def _sac_step(self, batch: Batch, n_demo: int) -> dict[str, Tensor]:
        """SAC / G-PAYN, and OERLD when the last ``n_demo`` rows of ``batch`` are demonstrations."""
        policy = self.actor.sample(batch.obs, self.generator)
        alpha = self.log_alpha.detach().exp()  # the value before this update's alpha step, as in SB3
        metrics = {"alpha": alpha, "entropy": -policy.log_prob.detach().mean()}
        if self.cfg.learn_alpha:
            metrics |= self._alpha_step(policy.log_prob)
        critic_loss, q_data, q_pi = self._critic_loss_and_score(batch, self._td_target(batch, alpha), policy.action)

        actor_loss = sac.actor_loss(policy.log_prob, q_pi, alpha)
        if n_demo > 0:
            metrics["sac_actor_loss"] = actor_loss.detach()
            demo = slice(len(batch) - n_demo, len(batch))
            mask = oerld.q_filter(q_data[:, demo], q_pi[:, demo])
            bc = oerld.filtered_bc_loss(policy.action[demo], batch.action[demo], mask)
            actor_loss = oerld.actor_loss(actor_loss, bc, self.cfg.oerld_bc_weight)
            metrics |= {"bc_loss": bc.detach(), "q_filter_rate": mask.float().mean()}
        self._step(self.actor_optimizer, actor_loss)
        if not self.cfg.actor_uses_updated_critic:
            self._step(self.critic_optimizer, critic_loss)
        metrics |= {"critic_loss": critic_loss.detach(), "q_mean": q_data.mean()}
        return metrics | {"actor_loss": actor_loss.detach()}

    def _awac_step(self, batch: Batch) -> dict[str, Tensor]:
        """AWAC: entropy-free critic target, then the advantage-weighted actor step (d3rlpy order)."""
        target = self._td_target(batch, alpha=torch.zeros((), device=self.device))
        with torch.no_grad():
            pi_action = self.actor.sample(batch.obs, self.generator).action
        # score the buffer actions and a policy sample with the same critic (the updated one in d3rlpy's order)
        critic_loss, q_data, q = self._critic_loss_and_score(batch, target, torch.stack([batch.action, pi_action]))
        weights = awac.advantage_weights(awac.advantage(q[:, 0], q[:, 1]), self.cfg.awac_lambda)
        log_prob = self.actor.log_prob(batch.obs, batch.action)
        actor_loss = awac.actor_loss(log_prob, weights)
        self._step(self.actor_optimizer, actor_loss)
        if not self.cfg.actor_uses_updated_critic:
            self._step(self.critic_optimizer, critic_loss)
        metrics = {"critic_loss": critic_loss.detach(), "q_mean": q_data.mean(), "actor_loss": actor_loss.detach()}
        return metrics | {"awac_weight_max": weights.max(), "log_prob_data": log_prob.detach().mean()}

    def _td_target(self, batch: Batch, alpha: Tensor) -> Tensor:
        with torch.no_grad():
            next_policy = self.actor.sample(batch.next_obs, self.generator)
            next_q = self.critic_target(batch.next_obs, next_policy.action)
            log_prob = next_policy.log_prob
            return sac.critic_target(batch.reward, batch.terminated, next_q, log_prob, alpha, self.cfg.gamma)

    def _critic_loss_and_score(self, batch: Batch, target: Tensor, actions: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """Critic loss on (s, a); returns it, the pre-step Q(s, a) (detached) and Q(s, ``actions``).

        ``actions`` is (B, A) or (K, B, A); its Q-values carry gradients to ``actions`` only. With
        ``actor_uses_updated_critic`` (SB3 / d3rlpy order) the critic steps here and ``actions`` are scored by the
        stepped critic. Otherwise both come from the pre-step critic, sharing the observation projection of its first
        layer, and the caller steps the critic after the actor's backward pass.
        """
        if self.cfg.actor_uses_updated_critic:
            q = self.critic(batch.obs, batch.action)
            loss = sac.critic_loss(q, target)
            self._step(self.critic_optimizer, loss)
            return loss, q.detach(), self.critic(batch.obs, actions, detach_params=True)
        features = self.critic.obs_features(batch.obs)
        q = self.critic.q_from_features(features, batch.action)
        q_actions = self.critic.q_from_features(features.detach(), actions, detach_params=True)
        return sac.critic_loss(q, target), q.detach(), q_actions

    def _alpha_step(self, log_prob: Tensor) -> dict[str, Tensor]:
        loss = sac.alpha_loss(self.log_alpha, log_prob, self.target_entropy)
        self._step(self.alpha_optimizer, loss)
        return {"alpha_loss": loss.detach()}

    @staticmethod
    def _step(optimizer: torch.optim.Optimizer, loss: Tensor) -> None:
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()

    @torch.no_grad()
    def polyak_update(self, tau: float) -> None:
        """target <- (1 - tau) * target + tau * online for every critic parameter (tau = 1 copies)."""
        for target, online in zip(self.critic_target.parameters(), self.critic.parameters(), strict=True):
            target.lerp_(online, tau)

    def _check_finite(self, metrics: dict[str, Tensor]) -> None:
        losses = {k: v for k, v in metrics.items() if k.endswith("loss")}
        if not bool(torch.isfinite(torch.stack(list(losses.values()))).all()):
            raise NonFiniteLossError({k: float(v) for k, v in losses.items()}, self.num_updates)

    # --- persistence ------------------------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, object]:
        """Everything an exact resume needs (networks, optimizers, temperature, counters, sampling RNG).

        Like ``torch`` state dicts, the tensors are references to the live state: save (or deep-copy) before updating.
        """
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "critic_target": self.critic_target.state_dict(),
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
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"])
        self.actor_optimizer.load_state_dict(state["actor_optimizer"])
        self.critic_optimizer.load_state_dict(state["critic_optimizer"])
        self.alpha_optimizer.load_state_dict(state["alpha_optimizer"])
        self.num_updates = int(state["num_updates"])
        self.generator.set_state(state["generator"])
