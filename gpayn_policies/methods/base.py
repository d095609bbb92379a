"""What a method is: a config (SAC core + its own fields), where demonstrations go (``place_demos``), an update
schedule and its update (its losses, stepped through the agent's pieces).

The training loop and the agent only talk to this interface; a new method is one module that subclasses ``Method``
and registers itself (``gpayn_policies.methods.register``), e.g.::

    @register
    class MyMethod(SAC):
        name = "mine"
        config_class = MyConfig
        def actor_objective(self, agent, policy, q_pi, alpha, batch, n_demo): ...
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, ClassVar, Literal

import torch
from torch import Tensor

from gpayn_policies.buffer import Batch, ReplayBuffer
from gpayn_policies.config import SACConfig
from gpayn_policies.errors import PolicyConfigError

if TYPE_CHECKING:
    from gpayn_policies.agent import SACAgent
    from gpayn_policies.networks import BCActor

DemoPlacement = Literal["none", "agent_buffer", "separate_buffer"]
NewBuffer = Callable[[int], ReplayBuffer]
"""Makes an empty replay buffer of the given capacity (for a separate demo buffer)."""


# --- where the demonstrations go: a method sets ``demos`` (its label) and ``place_demos`` to one of these ----------
def no_demos(method: Method, demos: Batch, buffer: ReplayBuffer, new_buffer: NewBuffer) -> ReplayBuffer | None:
    """The method learns from its own experience only."""
    raise PolicyConfigError(f"method {method.name!r} uses no demonstrations")


def into_agent_buffer(method: Method, demos: Batch, buffer: ReplayBuffer, new_buffer: NewBuffer
                      ) -> ReplayBuffer | None:
    """The demos seed the agent's replay buffer (G-PAYN, AWAC); no separate buffer."""
    buffer.extend(demos)
    return None


def into_separate_buffer(method: Method, demos: Batch, buffer: ReplayBuffer, new_buffer: NewBuffer
                         ) -> ReplayBuffer | None:
    """The demos fill a separate, never overwritten buffer of their own (OERLD, RLPD, IBRL), returned."""
    demo_buffer = new_buffer(len(demos))
    demo_buffer.extend(demos)
    return demo_buffer


class Method:
    """A learning method on the shared SAC core. Subclasses set the class attributes and implement ``update``."""

    name: ClassVar[str]
    """Registry name (``--method``)."""
    config_class: ClassVar[type[SACConfig]] = SACConfig
    demos: ClassVar[DemoPlacement] = "none"
    """Where the dataset's transitions go (the label cards and logs show): nowhere, into the agent's replay buffer, or
    into a separate frozen one. ``place_demos`` puts them there."""
    place_demos: ClassVar[Callable[..., ReplayBuffer | None]] = no_demos
    """``place_demos(demos, buffer, new_buffer)``: put the dataset's transitions where the method learns from them,
    the agent's ``buffer`` or a separate one from ``new_buffer(rows)``; returns the separate one or None."""
    demos_in_agent_buffer: ClassVar[bool] = False
    """Whether the demos live in the agent buffer (and so in a checkpoint that saves it); otherwise a resumed run
    places them again."""
    summary: ClassVar[str] = ""
    """One line for ``--method`` help and cards."""

    def __init__(self, cfg: SACConfig) -> None:
        if not isinstance(cfg, self.config_class):
            raise TypeError(f"method {self.name!r} needs a {self.config_class.__name__}, got {type(cfg).__name__}")
        if cfg.demo_fraction is not None and not self.demos_in_agent_buffer:
            why = "uses no demonstrations" if self.demos == "none" else "draws its demo rows from a separate buffer"
            raise PolicyConfigError(f"demo_fraction applies to methods whose demos seed the agent buffer (gpayn, "
                                    f"awac); {self.name!r} {why}")
        if cfg.offline_updates and self.demos == "none":
            raise PolicyConfigError(f"offline_updates trains on demonstrations; method {self.name!r} uses none")
        self.cfg = cfg

    # --- data and schedule (the loop reads these) ---------------------------------------------------------------
    @property
    def uses_demos(self) -> bool:
        return self.demos != "none"

    @property
    def keep_demos(self) -> bool:
        """Protect the demo rows of the agent buffer from being overwritten (always under ``demo_fraction``)."""
        return self.cfg.demo_fraction is not None

    @property
    def demo_rows(self) -> int:
        """Rows of each agent-buffer batch drawn from its kept demos (``demo_fraction``); 0: uniform over the buffer."""
        return self.cfg.demo_rows

    @property
    def demo_batch_size(self) -> int:
        """Rows sampled from the separate demo buffer per update (0: none)."""
        return 0

    @property
    def online_batch_size(self) -> int:
        """Rows sampled from the agent's replay buffer per update."""
        return self.cfg.batch_size

    @property
    def offline_steps(self) -> int:
        """Gradient steps on the demonstrations alone before online training (``offline_updates``)."""
        return self.cfg.offline_updates

    @property
    def schedule(self) -> tuple[int, int]:
        """(env steps between update rounds, gradient steps per round) of online training."""
        return self.cfg.train_freq, self.cfg.gradient_steps

    @property
    def actor_weight_decay(self) -> float:
        """Adam (coupled) weight decay of the actor."""
        return 0.0

    def describe(self) -> str:
        """The schedule as the card states it (with the core's data levers, where set)."""
        every, n = self.schedule
        text = f"{n} gradient step{'s' if n > 1 else ''} every {every} env step{'s' if every > 1 else ''}"
        if self.offline_steps:
            text = f"{self.offline_steps} offline gradient steps on the demos, then {text}"
        if self.demo_rows:
            text += f"; {self.demo_rows} of {self.cfg.batch_size} rows per batch from the kept demos"
        if self.cfg.n_step > 1:
            text += f"; {self.cfg.n_step}-step returns"
        return text

    # --- acting and extra networks (IBRL; the defaults change nothing) --------------------------------------------
    def acting_module(self, agent: SACAgent, actor: torch.nn.Module) -> torch.nn.Module:
        """The policy the loop and evaluation act with, built around ``actor`` (the online or averaged actor): any
        module with ``act(obs, deterministic, generator)``. Its parameters are what the learner copies to the acting
        copy after each round. Default: the actor itself."""
        return actor

    def make_bc_actor(self, obs_dim: int, action_dim: int, generator: torch.Generator,
                      matmul_dtype: torch.dtype) -> BCActor | None:
        """A behaviour-cloned actor the agent holds (and checkpoints) beside its actor; None: the method has none."""
        return None

    @property
    def bc_lr(self) -> float:
        """Adam learning rate of ``make_bc_actor``'s actor."""
        raise NotImplementedError

    @property
    def pretrain_steps(self) -> int:
        """``pretrain`` steps on demo batches before the offline updates and the first env step (IBRL: BC)."""
        return 0

    def pretrain(self, agent: SACAgent, batch: Batch) -> dict[str, Tensor]:
        """One pretraining step on demo rows ``batch``; returns detached 0-d metrics."""
        raise NotImplementedError

    # --- learning -----------------------------------------------------------------------------------------------
    def update(self, agent: SACAgent, batch: Batch, demo_batch: Batch | None) -> dict[str, Tensor]:
        """One gradient step of every network on ``batch`` (+ ``demo_batch``); returns detached 0-d metrics."""
        raise NotImplementedError
