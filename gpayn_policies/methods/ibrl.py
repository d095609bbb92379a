"""IBRL (Hu, Mirchandani, Sadigh 2023, "Imitation Bootstrapped Reinforcement Learning") on the SAC core.

A BC actor mu_BC is trained on the demos first (``bc_updates`` steps, MSE), then frozen. From then on it proposes an
action next to the RL actor's, and the critic decides:

- **acting** (actor proposal): a_RL ~ pi(.|s) and a_BC = mu_BC(s); the loop takes a_BC with probability
  softmax(beta * [Q(s, a_RL), Q(s, a_BC)]) (``act_selection: soft``, beta 10: the released ``ibrl_soft`` that the
  paper's state-based runs use) or the one with the higher Q (``greedy``); Q is the minimum over the target critics;
- **evaluation**: the deterministic pair tanh(mu(s)), mu_BC(s) and the *greedy* choice (argmax Q), so an
  evaluation depends on the weights and the states only (the released code also reports this as its greedy score;
  its main score keeps the soft choice);
- **TD target** (bootstrap proposal): y = r + gamma^k (1 - terminated) * max_{a in {a'_RL, mu_BC(s')}} min_{i in S}
  Qbar_i(s', a), the same random subset S for both (greedy, the paper's equation);
- **actor loss**: the RL actor maximises the ensemble minimum (IBRL's TD3 actor), no BC term.

The rest is RLPD's recipe (``methods/prior_data.py``) at the released state-based IBRL values
(``hengyuan-hu/ibrl`` ``release/cfgs/robomimic_rl/*_state_ibrl.yaml``, ``rl/q_agent.py``, ``bc/bc_policy.py``): 5
LayerNorm critics with a random-pair minimum, 5 critic steps and 1 actor step per 2 env steps, lr 1e-4, tau 0.01,
3-step returns; BC: 3 x 1024 ReLU with dropout 0.5, tanh output, Adam 1e-4, batch 256, 100k steps.

Deviations: SAC instead of TD3 (the core's squashed-Gaussian actor and temperature; the TD target carries no
entropy term, which a BC proposal would not have); the demos in a separate buffer with 50/50 batches, as RLPD
(the released IBRL puts its demos into the one replay buffer and samples uniformly); no 30 warm-up episodes acted by
the BC policy and no grad-norm clipping of the BC steps; the core's network sizes for the RL actor and critics; and
the acting Q is the minimum over all target critics, where the released code draws a random pair per call.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar, Literal

import torch
from torch import Tensor, nn

from gpayn_policies.buffer import Batch
from gpayn_policies.errors import PolicyConfigError
from gpayn_policies.methods import register
from gpayn_policies.methods.prior_data import ActorQ, PriorDataConfig, PriorDataSAC
from gpayn_policies.networks import BCActor

if TYPE_CHECKING:
    from gpayn_policies.agent import SACAgent

Selection = Literal["soft", "greedy"]


def bc_loss(bc_action: Tensor, demo_action: Tensor) -> Tensor:
    """Squared error summed over the action dimensions, averaged over the rows (IBRL's ``StateBcPolicy.loss``)."""
    return (bc_action - demo_action).square().sum(dim=-1).mean()


def select(q: Tensor, soft: bool, beta: float, generator: torch.Generator | None) -> Tensor:
    """Index (B,) of the chosen proposal from its Q-values (K, B): the argmax (ties: the first, the RL action), or
    with ``soft`` a draw from softmax(beta * Q) over the K proposals."""
    if not soft:
        return q.argmax(dim=0)
    probs = torch.softmax(beta * q, dim=0).T  # (B, K)
    return torch.multinomial(probs, 1, generator=generator).squeeze(1)


class ProposalPolicy(nn.Module):
    """IBRL's acting policy: the RL actor and the BC actor propose, ``critic`` (the minimum over its members)
    chooses. A module, so the learner's acting copy carries (and refreshes) all three networks."""

    def __init__(self, actor: nn.Module, bc_actor: BCActor, critic: nn.Module, selection: Selection,
                 beta: float) -> None:
        super().__init__()
        self.actor, self.bc_actor, self.critic = actor, bc_actor, critic
        self.selection, self.beta = selection, beta

    def proposals(self, obs: Tensor, deterministic: bool, generator: torch.Generator | None) -> Tensor:
        """(2, B, A): the RL actor's action (its sample, or tanh(mu)) and the BC action."""
        return torch.stack([self.actor.act(obs, deterministic, generator), self.bc_actor(obs)])

    def act(self, obs: Tensor, deterministic: bool, generator: torch.Generator | None) -> Tensor:
        """The chosen proposal per row (B, A); ``deterministic`` (evaluation) always chooses greedily."""
        proposals = self.proposals(obs, deterministic, generator)
        q = self.critic(obs, proposals).min(dim=0).values  # (2, B)
        choice = select(q, not deterministic and self.selection == "soft", self.beta, generator)
        return proposals[choice, torch.arange(obs.shape[0], device=obs.device)]


@dataclass
class IBRLConfig(PriorDataConfig):
    """The released state-based IBRL values (see the module docstring) on RLPD's shared fields."""

    method: ClassVar[str] = "ibrl"

    n_critics: int = 5
    """IBRL ``state_critic.num_q``."""
    target_subset: int = 2
    """IBRL ``num_k``: the TD target's minimum over a random 2."""
    actor_q: ActorQ = "min"
    """IBRL's actor maximises the minimum over all critics."""
    actor_lr: float = 1e-4
    critic_lr: float = 1e-4
    tau: float = 0.01
    n_step: int = 3
    train_freq: int = 2
    """IBRL ``update_freq``: an update round every 2 env steps."""
    gradient_steps: int = 5
    """IBRL ``num_critic_update``: 5 critic steps per round."""
    actor_update_interval: int = 5
    """One actor step per round (IBRL: "in RED-Q, only update actor once")."""
    bc_updates: int = 100_000
    """BC steps on the demos before online training (IBRL: 10 epochs x 10k steps); the BC actor is frozen after."""
    bc_lr: float = 1e-4
    """Adam learning rate of the BC steps."""
    bc_hidden_sizes: tuple[int, ...] = (1024, 1024, 1024)
    """Hidden layer widths of the BC actor (ReLU)."""
    bc_dropout: float = 0.5
    """Dropout after each hidden layer of the BC actor while it trains."""
    act_selection: Selection = "soft"
    """How acting chooses between the proposals: "soft" (softmax(beta * Q), the released ``ibrl_soft``) or "greedy"
    (argmax Q). Evaluation is always greedy."""
    selection_beta: float = 10.0
    """Inverse temperature beta of the soft choice (IBRL ``soft_ibrl_beta``)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        self.bc_hidden_sizes = tuple(self.bc_hidden_sizes)
        if not self.bc_hidden_sizes or any(not isinstance(h, int) or h <= 0 for h in self.bc_hidden_sizes):
            raise PolicyConfigError(f"bc_hidden_sizes must be a non-empty tuple of positive ints, got "
                                    f"{self.bc_hidden_sizes}; IBRL: (1024, 1024, 1024)")
        self._check_non_negative_int("bc_updates")
        for name in ("bc_lr", "selection_beta"):
            self._check_positive(name)
        if not 0.0 <= self.bc_dropout < 1.0:
            raise PolicyConfigError(f"bc_dropout must be in [0, 1), got {self.bc_dropout}; IBRL: 0.5")
        self._check_choice("act_selection", self.act_selection, Selection)
        if self.backup_entropy:
            raise PolicyConfigError("ibrl bootstraps the BC proposal too, which has no log pi: backup_entropy must "
                                    "be false")


@register
class IBRL(PriorDataSAC):
    name = "ibrl"
    config_class = IBRLConfig
    summary = ("IBRL: a BC actor pre-trained on the demos proposes actions beside the RL actor, for acting and the "
               "TD target, chosen by Q; RLPD-style ensemble and 50/50 batches")

    # --- the BC actor ---------------------------------------------------------------------------------------------
    def make_bc_actor(self, obs_dim: int, action_dim: int, generator: torch.Generator,
                      matmul_dtype: torch.dtype) -> BCActor:
        return BCActor(obs_dim, action_dim, self.cfg.bc_hidden_sizes, self.cfg.bc_dropout, generator=generator,
                       matmul_dtype=matmul_dtype)

    @property
    def bc_lr(self) -> float:
        return self.cfg.bc_lr

    @property
    def pretrain_steps(self) -> int:
        return self.cfg.bc_updates

    def pretrain(self, agent: SACAgent, batch: Batch) -> dict[str, Tensor]:
        loss = bc_loss(agent.bc_actor(batch.obs, generator=agent.generator), batch.action)
        agent.bc_step(loss)
        return {"bc_loss": loss.detach()}

    def describe(self) -> str:
        choice = f"soft (beta {self.cfg.selection_beta:g})" if self.cfg.act_selection == "soft" else "greedy"
        return (f"{self.cfg.bc_updates} BC updates of the proposal actor on the demos (then frozen), then "
                f"{super().describe()}; acting chooses between the RL and BC proposals by Q, {choice}")

    # --- proposals --------------------------------------------------------------------------------------------------
    def acting_module(self, agent: SACAgent, actor: nn.Module) -> ProposalPolicy:
        return ProposalPolicy(actor, agent.bc_actor, agent.critic_target, self.cfg.act_selection,
                              self.cfg.selection_beta)

    def next_actions(self, agent: SACAgent, next_obs: Tensor) -> tuple[Tensor, Tensor]:
        """The RL actor's sample and the BC action at s' (2, B, A); log pi of the sample."""
        sample = agent.actor.sample(next_obs, agent.generator)
        return torch.stack([sample.action, agent.bc_actor(next_obs)]), sample.log_prob

    def target_metrics(self, choice: Tensor) -> dict[str, Tensor]:
        return {"bc_target_rate": choice.float().mean()}
