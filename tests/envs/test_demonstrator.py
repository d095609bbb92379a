"""The scripted demonstrator really grasps: it lifts the sugar box with both perception-based generators."""

from __future__ import annotations

import numpy as np
import pytest

from envs import ICubGraspEnv
from envs.demonstrator import DemoConfig, ScriptedDemonstrator, run_episode

# Seeds checked to succeed with each generator (see benchmarks/demo_success.py for the rates over many seeds).
SEEDS = {"superquadric": 0, "vgn": 0}


@pytest.mark.parametrize("generator", sorted(SEEDS))
def test_lifts_the_sugar_box(generator: str) -> None:
    env = ICubGraspEnv(object="004_sugar_box", grasp_generator=generator)
    steps, reset_info = run_episode(env, ScriptedDemonstrator(), seed=SEEDS[generator])
    info = steps[-1][5]
    assert info["cause"] == "success", info
    assert info["object_z"] > reset_info["object_init_pose"][2] + 0.10
    assert steps[-1][0]["touch"].sum() >= 2
    cfg = DemoConfig()
    assert len(steps) > cfg.approach_steps + cfg.close_steps  # approach, full close, then lift
    env.close()


def test_actions_are_in_policy_space_and_follow_the_stages(sugar_env) -> None:
    obs, _ = sugar_env.reset(seed=0)
    demo = ScriptedDemonstrator()
    demo.reset(sugar_env)
    stages, actions = [], []
    for _ in range(600):
        stages.append(demo.stage)
        a = demo.act(obs)
        actions.append(a)
        obs, _, term, trunc, _ = sugar_env.step(a)
        if term or trunc:
            break
    actions = np.array(actions)
    assert actions.dtype == np.float32 and np.all(np.abs(actions) <= 1.0)
    assert stages[0] == "approach" and stages[60] == "close" and stages[-1] in ("close", "lift")
    # Approach: pure Cartesian motion along the pre-grasp line; closing: no Cartesian motion.
    assert np.all(actions[:50, 6:] == 0) and np.any(actions[:50, :3] != 0)
    assert np.all(actions[60:540, :6] == 0)
    # The thumb opposition moves during closing (the reference's never did).
    assert np.any(actions[60:540, 7] != 0)
