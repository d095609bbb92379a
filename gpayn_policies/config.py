"""Training config for the four compared methods: SAC, G-PAYN, OERLD and AWAC share one ``SACConfig``.

The defaults are the G-PAYN paper's (Ceola et al. 2023), as set by the reference code
(``examples/configs/exp_gpayn`` on top of SB3 1.5.0 SAC):

- Adam, lr 3e-4 for the actor, the twin critic and the entropy temperature;
- gamma 0.99, tau 0.005, target update every gradient step, batch 256, buffer 1e6 transitions;
- ReLU MLPs with two hidden layers of 1024 units for the actor and each critic;
- target entropy -15 (= -|A| for the 15-D iCub action), initial temperature 1.0;
- 1 gradient step per 10 environment steps, 5e6 environment steps, no warm-up with random actions.

The methods differ only in how demonstrations enter the update (``method``):

- ``"sac"``: no demonstrations.
- ``"gpayn"``: SAC whose replay buffer starts full of demonstrations, which online data overwrites oldest first.
- ``"oerld"``: SAC plus a separate demo buffer; each update adds ``oerld_demo_batch`` demo rows and a Q-filtered BC
  term to the actor loss (Nair et al. 2018, as ported to SAC by the reference code).
- ``"awac"``: advantage-weighted actor (Nair et al. 2020), ``awac_offline_steps`` updates on the demos, then one update
  per environment step online.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

from gpayn_policies.errors import PolicyConfigError

Method = Literal["sac", "gpayn", "oerld", "awac"]
DemoReplacement = Literal["fifo_demos_first", "keep_demos"]


@dataclass
class SACConfig:
    """Hyperparameters of the shared SAC core and of the method-specific terms (paper defaults)."""

    method: Method = "sac"
    """Which algorithm the update runs: "sac", "gpayn", "oerld" or "awac"."""

    # --- optimisation -------------------------------------------------------------------------------------------
    actor_lr: float = 3e-4
    """Adam learning rate of the actor."""
    critic_lr: float = 3e-4
    """Adam learning rate of the twin critic."""
    alpha_lr: float = 3e-4
    """Adam learning rate of log(alpha), the entropy temperature."""
    gamma: float = 0.99
    """Discount factor per environment step."""
    tau: float = 0.005
    """Polyak factor of the target critic: target <- (1 - tau) * target + tau * online."""
    target_update_interval: int = 1
    """Gradient steps between two Polyak updates of the target critic."""
    batch_size: int = 256
    """Transitions per gradient step (OERLD adds ``oerld_demo_batch`` demo rows on top)."""

    actor_uses_updated_critic: bool = True
    """True (reference SB3 SAC and d3rlpy AWAC order): the actor loss sees the critic after this update's critic step.
    False (softlearning / rlkit order): all losses use the pre-update networks, so the critic's observation projection
    is shared by the critic and actor losses (about 10% fewer FLOPs per update at the paper's sizes)."""

    # --- networks -----------------------------------------------------------------------------------------------
    hidden_sizes: tuple[int, ...] = (1024, 1024)
    """Hidden layer widths of the actor and of each critic (ReLU MLPs)."""
    n_critics: int = 2
    """Number of Q-functions in the critic ensemble; targets and the actor use their minimum."""
    log_std_min: float = -20.0
    """Lower clamp of the actor's log standard deviation."""
    log_std_max: float = 2.0
    """Upper clamp of the actor's log standard deviation."""

    # --- entropy temperature --------------------------------------------------------------------------------------
    initial_alpha: float = 1.0
    """Entropy temperature at the start of training (SB3 ``ent_coef="auto"``)."""
    learn_alpha: bool = True
    """Tune alpha towards ``target_entropy``; False keeps ``initial_alpha`` fixed."""
    target_entropy: float | None = -15.0
    """Target policy entropy [nats] for alpha tuning; None means -action_dim."""

    # --- data collection ------------------------------------------------------------------------------------------
    buffer_size: int = 1_000_000
    """Replay-buffer capacity [transitions]."""
    total_steps: int = 5_000_000
    """Environment steps of online training."""
    train_freq: int = 10
    """Environment steps between two rounds of gradient steps (SAC, G-PAYN, OERLD)."""
    gradient_steps: int = 1
    """Gradient steps per round (SAC, G-PAYN, OERLD): 1 per 10 env steps in the paper."""
    learning_starts: int = 0
    """Environment steps with uniformly random actions before the first update (the paper uses 0)."""

    # --- G-PAYN -----------------------------------------------------------------------------------------------------
    demo_replacement: DemoReplacement = "fifo_demos_first"
    """G-PAYN buffer policy: "fifo_demos_first" (reference: online rows overwrite the oldest rows, i.e. the demos,
    first) or "keep_demos" (demos are never overwritten; online rows recycle the online part only)."""

    # --- OERLD ------------------------------------------------------------------------------------------------------
    oerld_demo_batch: int = 32
    """Demo rows added to every OERLD batch (reference: ceil(256 / 8))."""
    oerld_bc_weight: float | None = None
    """Weight of the Q-filtered BC loss; None means 1 / actor_lr (the reference divides the BC loss by the lr)."""

    # --- AWAC -------------------------------------------------------------------------------------------------------
    awac_lambda: float = 0.3
    """AWAC temperature lambda of the advantage weights softmax(A / lambda)."""
    awac_offline_steps: int = 25_000
    """Gradient steps on the demonstrations before online AWAC training starts."""
    awac_updates_per_step: int = 1
    """Gradient steps per environment step during online AWAC (the reference: 1 per step)."""
    awac_actor_weight_decay: float = 1e-4
    """Adam weight decay of the AWAC actor (d3rlpy 1.1.1 default used by the reference)."""

    # --- safety -----------------------------------------------------------------------------------------------------
    check_finite: bool = True
    """Raise ``NonFiniteLossError`` when a loss is NaN/inf (one host sync per update)."""

    def __post_init__(self) -> None:
        self.hidden_sizes = tuple(self.hidden_sizes)
        self._check_choice("method", self.method, Method)
        self._check_choice("demo_replacement", self.demo_replacement, DemoReplacement)
        for name in ("actor_lr", "critic_lr", "alpha_lr", "initial_alpha", "awac_lambda"):
            self._check_positive(name)
        for name in ("batch_size", "buffer_size", "train_freq", "gradient_steps", "target_update_interval",
                     "n_critics", "oerld_demo_batch", "awac_updates_per_step"):
            self._check_positive(name, integer=True)
        for name in ("total_steps", "learning_starts", "awac_offline_steps"):
            self._check_non_negative_int(name)
        if not 0.0 < self.gamma <= 1.0:
            raise PolicyConfigError(f"gamma must be in (0, 1], got {self.gamma}; the paper uses 0.99")
        if not 0.0 < self.tau <= 1.0:
            raise PolicyConfigError(f"tau must be in (0, 1], got {self.tau}; the paper uses 0.005 (1 = hard copy)")
        if not self.hidden_sizes or any(not isinstance(h, int) or h <= 0 for h in self.hidden_sizes):
            raise PolicyConfigError(
                f"hidden_sizes must be a non-empty tuple of positive ints, got {self.hidden_sizes}; paper: (1024, 1024)"
            )
        if not self.log_std_min < self.log_std_max:
            raise PolicyConfigError(
                f"log_std_min ({self.log_std_min}) must be below log_std_max ({self.log_std_max}); paper: -20 and 2"
            )
        if self.buffer_size < self.batch_size:
            raise PolicyConfigError(
                f"buffer_size ({self.buffer_size}) must be at least batch_size ({self.batch_size})"
            )
        if self.target_entropy is not None and not math.isfinite(self.target_entropy):
            raise PolicyConfigError(f"target_entropy must be finite or None (= -action_dim), got {self.target_entropy}")
        if self.awac_actor_weight_decay < 0:
            raise PolicyConfigError(f"awac_actor_weight_decay must be >= 0, got {self.awac_actor_weight_decay}")
        if self.oerld_bc_weight is None:
            self.oerld_bc_weight = 1.0 / self.actor_lr
        elif not (math.isfinite(self.oerld_bc_weight) and self.oerld_bc_weight >= 0):
            raise PolicyConfigError(
                f"oerld_bc_weight must be a finite number >= 0 or None (= 1 / actor_lr), got {self.oerld_bc_weight}"
            )

    # --- derived values ----------------------------------------------------------------------------------------------
    def resolved_target_entropy(self, action_dim: int) -> float:
        """The alpha-tuning target [nats]: ``target_entropy`` or, when None, ``-action_dim``."""
        return float(-action_dim) if self.target_entropy is None else float(self.target_entropy)

    @property
    def uses_demos(self) -> bool:
        """Whether the method needs demonstrations (all but plain SAC)."""
        return self.method != "sac"

    @property
    def update_schedule(self) -> tuple[int, int]:
        """(env steps between update rounds, gradient steps per round) of online training."""
        if self.method == "awac":
            return 1, self.awac_updates_per_step
        return self.train_freq, self.gradient_steps

    # --- validation helpers ----------------------------------------------------------------------------------------
    @staticmethod
    def _check_choice(name: str, value: object, literal: object) -> None:
        choices = get_args(literal)
        if value not in choices:
            raise PolicyConfigError(f"{name} must be one of {', '.join(map(repr, choices))}; got {value!r}")

    def _check_positive(self, name: str, *, integer: bool = False) -> None:
        value = getattr(self, name)
        if integer and (isinstance(value, bool) or not isinstance(value, int)):
            raise PolicyConfigError(f"{name} must be an int, got {value!r} ({type(value).__name__})")
        if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
            raise PolicyConfigError(f"{name} must be > 0, got {value!r}")

    def _check_non_negative_int(self, name: str) -> None:
        value = getattr(self, name)
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise PolicyConfigError(f"{name} must be an int >= 0, got {value!r}")
