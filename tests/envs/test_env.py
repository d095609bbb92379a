"""Gymnasium contract, seeded reproducibility, truncation, clear errors, and touch on every proxy object."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs
from envs import ICubGraspEnv
from envs.demonstrator import ScriptedDemonstrator
from envs.objects import PROXIES


def test_passes_gymnasium_env_checker(sugar_env) -> None:
    check_env(sugar_env, skip_render_check=True)


def test_registered_id_makes_the_env() -> None:
    env = gym.make(envs.ENV_ID, object="010_potted_meat_can")
    obs, _ = env.reset(seed=1)
    assert set(obs) == {"joints", "touch", "cartesian", "hand_rotation", "ik_target", "object_center", "object_pose",
                        "object_height"}
    assert env.action_space.shape == (15,)
    env.close()


def test_seeded_resets_are_reproducible(sugar_env) -> None:
    a, info_a = sugar_env.reset(seed=123)
    step_a = sugar_env.step(np.full(15, 0.3, np.float32))[0]
    b, info_b = sugar_env.reset(seed=123)
    step_b = sugar_env.step(np.full(15, 0.3, np.float32))[0]
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
        np.testing.assert_array_equal(step_a[k], step_b[k])
    np.testing.assert_array_equal(info_a["object_init_pose"], info_b["object_init_pose"])
    c, _ = sugar_env.reset(seed=124)
    assert not np.array_equal(a["object_center"], c["object_center"])


def test_reset_starts_at_the_5cm_pregrasp(sugar_env) -> None:
    obs, info = sugar_env.reset(seed=5)
    np.testing.assert_allclose(obs["cartesian"][:3], info["pregrasp_position"], atol=0.01)
    np.testing.assert_allclose(np.linalg.norm(info["pregrasp_position"] - info["grasp_position"]), 0.05, atol=1e-6)
    assert obs["touch"].sum() == 0


def test_timeout_is_truncation_not_termination() -> None:
    env = ICubGraspEnv(max_episode_steps=5)
    env.reset(seed=0)
    flags = [env.step(np.zeros(15, np.float32))[2:4] for _ in range(5)]
    assert flags[:4] == [(False, False)] * 4
    assert flags[4] == (False, True)
    env.close()


def test_actions_are_scaled_and_clipped(sugar_env) -> None:
    sugar_env.reset(seed=2)
    target = sugar_env._target_pos.copy()
    sugar_env.step(np.array([5.0, -1.0, 0.5] + [0.0] * 12, np.float32))
    np.testing.assert_allclose(sugar_env._target_pos - target, [0.002, -0.002, 0.001], atol=1e-12)


@pytest.mark.parametrize(("kwargs", "needle"), [
    ({"object": "banana"}, "004_sugar_box"),
    ({"obs_mode": "pixels"}, "state, vision"),
    ({"grasp_generator": "magic"}, "true_pose"),
    ({"render_mode": "human"}, "rgb_array"),
])
def test_bad_constructor_input_names_valid_choices(kwargs: dict, needle: str) -> None:
    with pytest.raises(ValueError, match=needle):
        ICubGraspEnv(**kwargs)


# Fixed seeds whose true-pose grasp closes on the object (see the closing note of the demo issue for rates).
TOUCH_SEEDS = {"004_sugar_box": 0, "006_mustard_bottle": 0, "010_potted_meat_can": 0, "021_bleach_cleanser": 0,
               "035_power_drill": 0}


@pytest.mark.parametrize("name", sorted(PROXIES))
def test_closing_the_hand_touches_each_proxy_with_two_fingertips(name: str) -> None:
    env = ICubGraspEnv(object=name)
    obs, _ = env.reset(seed=TOUCH_SEEDS[name])
    demo = ScriptedDemonstrator()
    demo.reset(env)
    while demo.stage != "lift":
        obs, _, terminated, truncated, info = env.step(demo.act(obs))
        assert not (terminated or truncated), info
    assert obs["touch"].sum() >= 2, obs["touch"]
    env.close()


def test_diverged_simulation_truncates_the_episode(sugar_env) -> None:
    sugar_env.reset(seed=0)
    sugar_env.data.qvel[sugar_env._obj_vadr:sugar_env._obj_vadr + 6] = 1e30  # MuJoCo will reset its state
    _, reward, terminated, truncated, info = sugar_env.step(np.zeros(15, np.float32))
    assert (reward, terminated, truncated, info["cause"], info["is_success"]) == (0.0, False, True, "sim_unstable",
                                                                                   False)
