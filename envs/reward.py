"""The paper's reward and termination rules as pure functions of named quantities (spec sections 2.5, 2.6, 9).

Kept free of MuJoCo so each rule can be tested on hand-made situations.
"""

from __future__ import annotations

from dataclasses import dataclass

from envs import constants as C


@dataclass(frozen=True)
class StepOutcome:
    """Reward, gymnasium flags, and the cause that ended the episode (None while it runs)."""

    reward: float
    terminated: bool
    truncated: bool
    cause: str | None

    @property
    def is_success(self) -> bool:
        return self.cause == "success"


NO_GRASP_CAUSE = "no_reachable_grasp"
CAUSES = ("success", "moved_object", "fell", "ik_failure", "timeout", "sim_unstable", NO_GRASP_CAUSE)
"""``sim_unstable``: MuJoCo diverged and reset its state; the episode is truncated without reward.
``no_reachable_grasp``: reset found no reachable grasp on any object pose it tried; the episode is truncated at its
first step without reward or simulation (``ICubGraspEnv.reset``).
"""
UNLEARNABLE_CAUSES = ("sim_unstable", NO_GRASP_CAUSE)
"""Causes whose final transition is never stored or learned from (no real dynamics behind it)."""


def shaped_reward(*, n_contacts: int, prev_n_contacts: int, dz: float, touched_2_before: bool, dist: float,
                  prev_dist: float, goal: bool) -> float:
    """Paper's shaped reward for one step.

    - contact change n_t - n_{t-1};
    - lift 1000 * dz, scaled by n_t / 5 when positive and n_t >= 2; unscaled when negative once 2 fingertips have
      touched (``touched_2_before`` includes this step);
    - 100 * (d_{t-1} - d_t), the hand-axis distance shaping, only until 2 fingertips have touched;
    - +1 on reaching the goal.
    """
    reward = float(n_contacts - prev_n_contacts)
    h = dz * 1000.0
    if h > 0 and n_contacts >= 2:
        reward += h * n_contacts / 5.0
    elif h < 0 and touched_2_before:
        reward += h
    if not touched_2_before:
        reward += 100.0 * (prev_dist - dist)
    if goal:
        reward += 1.0
    return reward


MIN_CONTACTS_FOR_SUCCESS = 2
"""Fingertips that must touch the object when it crosses the lift height for the lift to count as a grasp."""


def is_goal(object_z: float, lift_target_z: float, n_contacts: int) -> bool:
    """Lifted 10 cm *while held*: the reference tested the height only, but in this simulation a policy can flick
    the object up without grasping it (SAC found that within 1e5 steps), so >= 2 fingertip contacts are required."""
    return object_z > lift_target_z and n_contacts >= MIN_CONTACTS_FOR_SUCCESS


REWARD_VARIANTS = ("paper", "reference")
"""``paper``: every non-success end gets -1, IK failure included (the paper's text). ``reference``: an IK failure
ends the episode with the step's shaped reward and no penalty (the reference code)."""


def step_outcome(*, steps: int, object_z: float, lift_target_z: float, ik_failed: bool, max_steps: int,
                 shaped: float, n_contacts: int = MIN_CONTACTS_FOR_SUCCESS, variant: str = "paper") -> StepOutcome:
    """Apply the reference's evaluation order: timeout, moved object, then the shaped reward with goal/IK ends.

    Timeouts are reported as ``truncated`` (the reference stored them as terminals; we fix that knowingly).
    An IK failure ends the episode with -1 (``variant="paper"``, the default) or, as the reference code does, with
    the shaped reward and no penalty (``"reference"``): then a learner can prefer ending episodes through the IK to
    the shaped reward's negatives, which the CPU-budget runs did.
    """
    if steps >= max_steps:
        return StepOutcome(-1.0, False, True, "timeout")
    if object_z < C.MOVED_OBJECT_HEIGHT:
        cause = "fell" if object_z < C.FALLEN_OBJECT_HEIGHT else "moved_object"
        return StepOutcome(-1.0, True, False, cause)
    if is_goal(object_z, lift_target_z, n_contacts):
        return StepOutcome(shaped, True, False, "success")
    if ik_failed:
        return StepOutcome(-1.0 if variant == "paper" else shaped, True, False, "ik_failure")
    return StepOutcome(shaped, False, False, None)
