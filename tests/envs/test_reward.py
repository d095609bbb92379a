"""The paper's reward terms and terminations on hand-made situations, then on the real simulation."""

from __future__ import annotations

import numpy as np
import pytest

from envs import constants as C
from envs.reward import shaped_reward, step_outcome

BASE = dict(n_contacts=0, prev_n_contacts=0, dz=0.0, touched_2_before=False, dist=0.01, prev_dist=0.01, goal=False)


def r(**kw: object) -> float:
    return shaped_reward(**{**BASE, **kw})  # type: ignore[arg-type]


def test_contact_change_counts_fingertips() -> None:
    assert r(n_contacts=3, prev_n_contacts=1, touched_2_before=True) == pytest.approx(2.0)
    assert r(n_contacts=0, prev_n_contacts=2, touched_2_before=True) == pytest.approx(-2.0)


def test_lift_reward_is_scaled_by_touching_fingers() -> None:
    # 2 mm lift with 5 fingertips: +2; with 2 fingertips: +0.8; with 1 fingertip: nothing.
    assert r(n_contacts=5, prev_n_contacts=5, dz=0.002, touched_2_before=True) == pytest.approx(2.0)
    assert r(n_contacts=2, prev_n_contacts=2, dz=0.002, touched_2_before=True) == pytest.approx(0.8)
    assert r(n_contacts=1, prev_n_contacts=1, dz=0.002, touched_2_before=True) == pytest.approx(0.0)


def test_negative_lift_only_after_two_finger_touch() -> None:
    assert r(dz=-0.001, touched_2_before=True) == pytest.approx(-1.0)
    assert r(dz=-0.001, touched_2_before=False) == pytest.approx(0.0)


def test_distance_shaping_switches_off_after_touch() -> None:
    assert r(dist=0.01, prev_dist=0.02) == pytest.approx(1.0)
    assert r(dist=0.01, prev_dist=0.02, touched_2_before=True) == pytest.approx(0.0)


def test_goal_bonus() -> None:
    assert r(goal=True, touched_2_before=True) == pytest.approx(1.0)


def test_terminations_in_reference_order() -> None:
    kw = dict(lift_target_z=1.1, max_steps=2000, shaped=0.5)
    out = step_outcome(steps=10, object_z=1.0, ik_failed=False, **kw)
    assert (out.reward, out.terminated, out.truncated, out.cause) == (0.5, False, False, None)
    out = step_outcome(steps=10, object_z=1.11, ik_failed=False, n_contacts=2, **kw)
    assert out.terminated and not out.truncated and out.is_success and out.reward == 0.5
    # Above the lift height without a grasp (a flicked object) is not a success.
    out = step_outcome(steps=10, object_z=1.11, ik_failed=False, n_contacts=1, **kw)
    assert not out.terminated and out.cause is None
    out = step_outcome(steps=10, object_z=C.MOVED_OBJECT_HEIGHT - 0.01, ik_failed=False, **kw)
    assert out.terminated and out.cause == "moved_object" and out.reward == -1.0
    out = step_outcome(steps=10, object_z=0.5, ik_failed=False, **kw)
    assert out.terminated and out.cause == "fell" and out.reward == -1.0
    out = step_outcome(steps=10, object_z=1.0, ik_failed=True, **kw)
    assert out.terminated and out.cause == "ik_failure" and out.reward == -1.0  # the paper: -1 like any failure
    out = step_outcome(steps=10, object_z=1.0, ik_failed=True, variant="reference", **kw)
    assert out.terminated and out.cause == "ik_failure" and out.reward == 0.5  # the reference code: no penalty
    out = step_outcome(steps=2000, object_z=1.0, ik_failed=False, **kw)
    assert out.truncated and not out.terminated and out.cause == "timeout" and out.reward == -1.0


def test_lifting_a_grasped_object_in_simulation(sugar_env) -> None:
    """The scripted grasp of the sugar box: positive lift rewards while lifting, then success with the +1."""
    from envs.demonstrator import ScriptedDemonstrator

    env = sugar_env
    obs, _ = env.reset(seed=0)
    demo = ScriptedDemonstrator()
    demo.reset(env)
    lift_rewards, info, terminated, reward = [], {}, False, 0.0
    while not terminated:
        stage = demo.stage
        obs, reward, terminated, truncated, info = env.step(demo.act(obs))
        assert not truncated
        if stage == "lift" and not terminated:
            lift_rewards.append(reward)
    assert info["cause"] == "success" and info["is_success"]
    assert info["object_z"] > env._object_init_pose[2] + C.LIFT_HEIGHT
    assert np.mean(lift_rewards) > 0.5 and len(lift_rewards) >= 40
    assert reward > 1.0  # last lift increment plus the goal bonus
    assert obs["touch"].sum() >= 2
