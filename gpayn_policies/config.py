"""``SACConfig``: the shared SAC core's hyperparameters; each method's config (``gpayn_policies.methods``) extends it.

The defaults are the G-PAYN paper's (Ceola et al. 2023), as set by the reference code
(``examples/configs/exp_gpayn`` on top of SB3 1.5.0 SAC):

- Adam, lr 3e-4 for the actor, the twin critic and the entropy temperature;
- gamma 0.99, tau 0.005, target update every gradient step, batch 256, buffer 1e6 transitions;
- ReLU MLPs with two hidden layers of 1024 units for the actor and each critic;
- target entropy -15 (= -|A| for the 15-D iCub action), initial temperature 1.0;
- 1 gradient step per 10 environment steps, 5e6 environment steps, no warm-up with random actions.

Where demonstrations go and what the loss adds is the method's business: ``methods/gpayn.py``, ``methods/oerld.py``,
``methods/awac.py`` subclass this config with their own fields and defaults.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import ClassVar, get_args

from gpayn_policies.errors import PolicyConfigError


@dataclass
class SACConfig:
    """Hyperparameters of the shared SAC core (paper defaults); also plain SAC's config."""

    method: ClassVar[str] = "sac"
    """Registered name of the method this config belongs to (``gpayn_policies.methods``)."""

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
    critic_layer_norm: bool = False
    """LayerNorm after every hidden layer of the critics (before the ReLU), as RLPD: it bounds how far Q-values can
    extrapolate to actions the data never took. The paper's critics have none."""
    actor_ema_tau: float = 0.0
    """Polyak factor of an averaged copy of the actor, updated after every gradient step, that evaluation and the
    saved policy act with: ema <- (1 - tau) * ema + tau * actor. 0 (the paper's) evaluates the online actor; 0.005
    averages over ~200 updates, so a deterministic policy does not jump with each update round."""
    log_std_min: float = -20.0
    """Lower clamp of the actor's log standard deviation."""
    log_std_max: float = 2.0
    """Upper clamp of the actor's log standard deviation."""
    matmul_precision: str = "fp32"
    """"fp32" (the paper's), or "bf16": the large layers (both sides >= 64 wide) run as bf16 matmuls on bf16
    activations with fp32 parameters, gradients, optimizer state, output heads and losses (``networks.py``).
    Measured on a 2-core AMX-BF16 CPU: 1.3x faster updates at 2x256, 1.9x at the paper's 2583-d / 2x1024; SAC on
    Pendulum learns the same (``benchmarks/pendulum_speedups.py``). Slower on CPUs without bf16 units, hence
    "auto": bf16 where the device multiplies bf16 natively (``networks.native_bf16``), else fp32."""

    # --- entropy temperature --------------------------------------------------------------------------------------
    initial_alpha: float = 1.0
    """Entropy temperature at the start of training (SB3 ``ent_coef="auto"``)."""
    learn_alpha: bool = True
    """Tune alpha towards ``target_entropy``; False keeps ``initial_alpha`` fixed."""
    target_entropy: float | None = -15.0
    """Target policy entropy [nats] for alpha tuning; None means -action_dim."""
    backup_entropy: bool = True
    """Include -alpha * log pi(a'|s') in the TD target (SAC); False backs up Q-values only (RLPD on sparse tasks)."""

    # --- data collection ------------------------------------------------------------------------------------------
    buffer_size: int = 1_000_000
    """Replay-buffer capacity [transitions]."""
    total_steps: int = 5_000_000
    """Environment steps of online training."""
    train_freq: int = 10
    """Environment steps between two rounds of gradient steps (1 per 10 env steps in the paper; AWAC: 1)."""
    gradient_steps: int = 1
    """Gradient steps per round."""
    learning_starts: int = 0
    """Environment steps with uniformly random actions before the first update (the paper uses 0)."""

    # --- levers on the data (issue 26; the defaults are the paper's and change nothing) ------------------------------
    demo_fraction: float | None = None
    """Share of every batch drawn from the demonstrations, the rest from the online rows. None (the paper's): uniform
    over the one agent buffer, so the demos' share falls as online data arrives (to ~20 % within the CPU budget's
    100k steps). A fraction keeps their weight fixed, as RLPD's 0.5; the demos are then never overwritten (they stay
    the protected prefix of the agent buffer, ``keep_demos``). For methods whose demos seed the agent buffer (gpayn,
    awac); OERLD and RLPD set their share with ``demo_batch`` / ``demo_ratio``."""
    n_step: int = 1
    """Rewards summed over up to n consecutive steps before bootstrapping with gamma**k (k <= n the steps taken), so
    a sparse success reward reaches the critic n times faster. The sum stops at an episode end (terminated: no
    bootstrap; truncated: bootstrap from the real state at the cut) and never spans two episodes, demos and online
    rows, or the buffer's write position. 1 (the paper's): one-step TD targets."""
    offline_updates: int = 0
    """Gradient steps on the demonstrations alone before the first environment step (AWAC's offline phase, 25k in
    its reference; any method that uses demos). 0 (the paper's G-PAYN): online learning from step 0."""

    # --- safety -----------------------------------------------------------------------------------------------------
    check_finite: bool = True
    """Raise ``NonFiniteLossError`` when a loss is NaN/inf (one host sync per update)."""

    def __post_init__(self) -> None:
        self.hidden_sizes = tuple(self.hidden_sizes)
        if self.matmul_precision not in ("fp32", "bf16", "auto"):
            raise PolicyConfigError(f"matmul_precision must be 'fp32', 'bf16' or 'auto', got {self.matmul_precision!r}")
        for name in ("actor_lr", "critic_lr", "alpha_lr", "initial_alpha"):
            self._check_positive(name)
        for name in ("batch_size", "buffer_size", "train_freq", "gradient_steps", "target_update_interval",
                     "n_critics"):
            self._check_positive(name, integer=True)
        for name in ("total_steps", "learning_starts", "offline_updates"):
            self._check_non_negative_int(name)
        self._check_positive("n_step", integer=True)
        if self.demo_fraction is not None:
            if isinstance(self.demo_fraction, bool) or not isinstance(self.demo_fraction, int | float) or not (
                    0.0 < self.demo_fraction < 1.0):
                raise PolicyConfigError(f"demo_fraction must be None (uniform sampling) or in (0, 1), got "
                                        f"{self.demo_fraction!r}")
            if not 1 <= self.demo_rows < self.batch_size:
                raise PolicyConfigError(f"demo_fraction {self.demo_fraction} of batch_size {self.batch_size} leaves "
                                        f"{self.demo_rows} demo rows; it must leave at least one demo and one online "
                                        "row")
        if not 0.0 < self.gamma <= 1.0:
            raise PolicyConfigError(f"gamma must be in (0, 1], got {self.gamma}; the paper uses 0.99")
        if not 0.0 < self.tau <= 1.0:
            raise PolicyConfigError(f"tau must be in (0, 1], got {self.tau}; the paper uses 0.005 (1 = hard copy)")
        if not 0.0 <= self.actor_ema_tau <= 1.0:
            raise PolicyConfigError(f"actor_ema_tau must be in [0, 1], got {self.actor_ema_tau} (0: none)")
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

    # --- derived values ----------------------------------------------------------------------------------------------
    @property
    def name(self) -> str:
        """The registered method this config belongs to (``method``; e.g. ``TrainConfig.method.name``)."""
        return self.method

    def resolved_target_entropy(self, action_dim: int) -> float:
        """The alpha-tuning target [nats]: ``target_entropy`` or, when None, ``-action_dim``."""
        return float(-action_dim) if self.target_entropy is None else float(self.target_entropy)

    @property
    def demo_rows(self) -> int:
        """Demo rows of every batch under ``demo_fraction`` (round(fraction * batch_size)); 0 when it is None."""
        return 0 if self.demo_fraction is None else round(self.demo_fraction * self.batch_size)

    @property
    def offline_steps(self) -> int:
        """``offline_updates`` under its former name (AWAC's field before it moved into the core)."""
        return self.offline_updates

    def to_dict(self) -> dict:
        """JSON-ready fields plus the method name (what checkpoints and cards store)."""
        d = dataclasses.asdict(self)
        d["hidden_sizes"] = list(self.hidden_sizes)
        return {"method": self.method, **d}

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
