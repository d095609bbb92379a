"""The Markov ``state`` observation: what each new element means in the simulation, that nothing in it wraps, and
that the paper's 23 inputs (``proprio``) are still the layout every earlier policy was trained on."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from envs import ICubGraspEnv
from envs import constants as C
from envs.observation import PROPRIO_NAMES, STATE_NAMES, observation_spec, record_vector
from envs.rotations import quat_to_matrix, ypr_to_matrix

OLD_23 = ([f"joints.{a}" for a in C.HAND_ACTUATORS]
          + [f"cartesian.{n}" for n in ("x", "y", "z", "yaw", "pitch", "roll")]
          + [f"touch.{f}" for f in C.FINGERS] + ["object_center.x", "object_center.y", "object_center.z"])


@pytest.fixture(scope="module")
def env():
    e = ICubGraspEnv(object="004_sugar_box", grasp_generator="true_pose", obs_mode="state")
    yield e
    e.close()


def test_modes_and_their_layouts() -> None:
    assert list(PROPRIO_NAMES) == OLD_23  # checkpoints and datasets before format 3
    assert observation_spec("proprio").dim == 23 and observation_spec("vision").dim == 23 + 2560
    assert observation_spec("state").dim == len(STATE_NAMES) == 42
    assert not {"cartesian.yaw", "cartesian.pitch", "cartesian.roll"} & set(STATE_NAMES)  # they wrap
    with pytest.raises(ValueError, match="valid choices: state, proprio, vision"):
        observation_spec("pixels")


def test_each_new_element_is_what_it_says(env: ICubGraspEnv) -> None:
    obs, _ = env.reset(seed=4)
    for _ in range(30):  # move a little so nothing is at its reset value by construction
        obs, *_ = env.step(np.r_[0.5, -0.3, 0.2, 0.4, -0.2, 0.3, np.zeros(9)].astype(np.float32))
    d = env.data
    hand_pos, hand_rot = d.site_xpos[env._site], d.site_xmat[env._site].reshape(3, 3)
    np.testing.assert_allclose(obs["hand_rotation"], np.r_[hand_rot[:, 0], hand_rot[:, 1]], atol=1e-6)
    np.testing.assert_allclose(ypr_to_matrix(obs["cartesian"][3:])[:, :2].T.ravel(), obs["hand_rotation"], atol=1e-5)
    target_pos, target_ypr = env.target_pose()
    np.testing.assert_allclose(obs["ik_target"][:3], target_pos - hand_pos, atol=1e-6)
    # the rotation vector turns the measured hand onto the IK target
    rv = obs["ik_target"][3:].astype(np.float64)
    angle = np.linalg.norm(rv)
    k = np.array([[0, -rv[2], rv[1]], [rv[2], 0, -rv[0]], [-rv[1], rv[0], 0]]) / max(angle, 1e-12)
    turn = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
    np.testing.assert_allclose(turn @ hand_rot, ypr_to_matrix(target_ypr), atol=1e-5)
    # the object's pose in the hand frame, back in the world, is the object's pose
    obj_pos, obj_rot = d.xpos[env._obj_body], d.xmat[env._obj_body].reshape(3, 3)
    np.testing.assert_allclose(hand_pos + hand_rot @ obs["object_pose"][:3], obj_pos, atol=1e-6)
    rel = obs["object_pose"][3:]
    np.testing.assert_allclose(hand_rot @ np.c_[rel[:3], rel[3:]], obj_rot[:, :2], atol=1e-5)
    np.testing.assert_allclose(obs["object_height"], obj_pos[2] - C.TABLE_TOP_Z, atol=1e-6)


def test_the_object_height_follows_the_object_at_reset(env: ICubGraspEnv) -> None:
    obs, _ = env.reset(seed=2)
    np.testing.assert_allclose(obs["object_height"][0] + C.TABLE_TOP_Z, env.object_pos[2], atol=1e-6)
    np.testing.assert_allclose(quat_to_matrix(env.object_quat)[:, 0], env.data.xmat[env._obj_body][[0, 3, 6]],
                               atol=1e-6)


def test_the_state_never_wraps_while_the_papers_angles_do(env: ICubGraspEnv) -> None:
    """Seed 0's hand starts with roll at -3.137 rad: a small rotation flips the paper's roll by ~2 pi; the Markov
    state moves by at most a step's worth."""
    spec, paper = observation_spec("state"), observation_spec("proprio")
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    prev_s, prev_p, jump_s, jump_p = spec.flatten(obs), paper.flatten(obs), 0.0, 0.0
    for _ in range(60):
        a = np.zeros(15, np.float32)
        a[3:6] = rng.uniform(-1, 1, 3)
        obs, _, term, trunc, _ = env.step(a)
        s, p = spec.flatten(obs), paper.flatten(obs)
        jump_s, jump_p = max(jump_s, float(np.abs(s - prev_s).max())), max(jump_p, float(np.abs(p - prev_p).max()))
        prev_s, prev_p = s, p
        if term or trunc:
            break
    assert jump_p > 6.0  # the paper's roll crossed +-pi
    assert jump_s < 0.2


def test_flatten_takes_batches_and_single_observations(env: ICubGraspEnv) -> None:
    obs, _ = env.reset(seed=1)
    batch = {k: np.stack([v, v]) for k, v in obs.items()}
    spec = observation_spec("state")
    np.testing.assert_array_equal(spec.flatten(batch)[1], spec.flatten(obs))
    np.testing.assert_array_equal(spec.from_record(record_vector(obs)), spec.flatten(obs))
    assert env.observation_space.contains(obs)


def test_a_checkpoint_from_before_the_markov_state_evaluates_in_its_own_mode(tmp_path: Path) -> None:
    """A checkpoint saved as ``state`` with the 23 inputs is a ``proprio`` policy: evaluate runs it in that mode."""
    from gpayn_policies.agent import SACAgent
    from gpayn_policies.checkpoint import from_pretrained, save_pretrained
    from gpayn_policies.config import SACConfig
    from gpayn_policies.train_config import TrainConfig

    agent = SACAgent(23, 15, SACConfig(hidden_sizes=(16, 16)), seed=0)
    ckpt = save_pretrained(agent, tmp_path / "old", obs_mode="state", obs_names=OLD_23)
    cfg = TrainConfig(method="sac", obs="state", object="004_sugar_box", generator="true_pose", max_episode_steps=5)
    (ckpt / "train_config.json").write_text(json.dumps(cfg.to_dict()))
    _, config = from_pretrained(ckpt)
    assert config["obs_mode"] == "proprio"
    proc = subprocess.run([sys.executable, "-m", "gpayn_policies.evaluate", str(ckpt), "--episodes", "1",
                           "--no-strip", "--envs", "1", "--out", str(tmp_path / "eval")],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "eval/summary.json").read_text())["episodes"] == 1
