"""The LeRobot env plugin (``envs.lerobot_env``): stock LeRobot 0.4.4 builds it from ``--env.type=gpayn_icub``, its
observations are our datasets' stored columns frame for frame, and ``lerobot-train`` / ``lerobot-eval`` run a policy
trained on a gpayn dataset in it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pyarrow.parquet as pq
import pytest
from lerobot.datasets.utils import dataset_to_policy_features
from lerobot.envs.factory import make_env
from lerobot.envs.utils import env_to_policy_features, preprocess_observation

from envs.lerobot_env import LEROBOT_ENV_ID, GpaynICubEnv, LeRobotEnvError
from envs.lerobot_env.env import task_text
from gpayn_data import features as F
from gpayn_data.collect import main as collect
from gpayn_data.metadata import episodes

os.environ.setdefault("HF_HUB_OFFLINE", "1")
STEPS = 15
BIN = Path(sys.executable).parent


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    """A state-only dataset: 2 true-pose demonstrations of 15 steps."""
    root = tmp_path_factory.mktemp("lerobot_env") / "demos"
    assert collect(["--repo", "local/demos", "--root", str(root), "--generator", "true_pose", "--episodes", "2",
                    "--max-episode-steps", str(STEPS)]) == 0
    return root


def _frames(root: Path):  # noqa: ANN202 - a pandas DataFrame
    return pq.read_table(sorted((root / "data").glob("*/*.parquet"))).to_pandas()


def _col(frames, key: str) -> np.ndarray:  # noqa: ANN001
    return np.stack(frames[key].to_numpy()).reshape(len(frames), -1)


@pytest.fixture(scope="module")
def success(tmp_path_factory) -> Path:
    """One true-pose demonstration run to its end: a lift (612 steps, ~12 s here)."""
    root = tmp_path_factory.mktemp("lerobot_env") / "success"
    assert collect(["--repo", "local/success", "--root", str(root), "--generator", "true_pose", "--episodes", "1"]) == 0
    return root


def _replay_through_lerobot(root: Path, episode_length: int) -> list[dict]:
    """Replay every episode's stored actions from its seed through LeRobot's own ``make_env``, checking what
    ``preprocess_observation`` feeds a policy against the stored columns at every frame; returns each episode's last
    step (its ``final_info`` and ends)."""
    env = make_env(GpaynICubEnv(object="004_sugar_box", grasp_generator="true_pose",
                                episode_length=episode_length))["gpayn_icub"][0]
    frames, table, ends = _frames(root), episodes(root=root), []
    try:
        assert env.call("_max_episode_steps") == (episode_length,)
        assert env.call("task_description") == (F.task_text("004_sugar_box"),)
        for index, seed in zip(table.index, table["seed"], strict=True):
            ep = frames[frames["episode_index"] == index].sort_values("frame_index")
            state, env_state = _col(ep, F.STATE), _col(ep, F.ENV_STATE)
            obs, _ = env.reset(seed=[int(seed)])
            for t, action in enumerate(_col(ep, F.ACTION)):
                policy_obs = preprocess_observation(obs)
                np.testing.assert_array_equal(policy_obs[F.STATE][0].numpy(), state[t], err_msg=f"step {t}")
                np.testing.assert_array_equal(policy_obs[F.ENV_STATE][0].numpy(), env_state[t], err_msg=f"step {t}")
                obs, reward, terminated, truncated, info = env.step(action[None])
                assert np.float32(reward[0]) == _col(ep, F.REWARD)[t, 0]
                assert (terminated[0], truncated[0]) == (_col(ep, F.DONE)[t, 0], _col(ep, F.TRUNCATED)[t, 0])
            final = info["final_obs"][0]  # the vector env reset the finished episode in the same step
            np.testing.assert_array_equal(final["agent_pos"], _col(ep, F.NEXT_STATE)[-1])
            np.testing.assert_array_equal(final["environment_state"], _col(ep, F.NEXT_ENV_STATE)[-1])
            ends.append({"steps": t + 1, "terminated": bool(terminated[0]), "truncated": bool(truncated[0]),
                         "is_success": bool(info["final_info"]["is_success"][0]),
                         "stored_success": bool(_col(ep, F.SUCCESS)[-1, 0])})
    finally:
        env.close()
    return ends


def test_replayed_demos_give_the_stored_columns_frame_for_frame(demos: Path) -> None:
    """Through LeRobot's own ``make_env`` and ``preprocess_observation`` (what a policy is fed), replaying each
    episode's stored actions from its seed returns its stored ``observation.state`` / ``observation.environment_state``
    at every frame, the stored next observation, reward, done and truncated: here two timeouts."""
    ends = _replay_through_lerobot(demos, STEPS)
    assert [(e["steps"], e["truncated"], e["is_success"], e["stored_success"]) for e in ends] == [
        (STEPS, True, False, False)] * 2


def test_a_lift_ends_with_is_success_where_lerobot_eval_reads_it(success: Path) -> None:
    """A successful demonstration replayed through the plugin ends terminated with ``final_info["is_success"]``
    True (what ``lerobot_eval.rollout`` counts for ``pc_success``), frame for frame equal to the stored one."""
    (end,) = _replay_through_lerobot(success, 2000)
    assert end["terminated"] and not end["truncated"] and end["is_success"] and end["stored_success"]
    assert 500 < end["steps"] < 2000


def test_the_head_camera_variant_returns_the_frames_collection_stores() -> None:
    """``pixels_state``: ``pixels.head`` is the uint8 HWC image the collector stores as ``observation.images.head``
    (``gpayn_data.recorder`` on the same seed), which LeRobot turns into the policy's CHW float image; the state is
    unchanged by rendering."""
    from envs.demonstrator import ScriptedDemonstrator
    from gpayn_data.recorder import make_env as make_collect_env
    from gpayn_data.recorder import record_episode

    steps = 4
    source = make_collect_env("004_sugar_box", "true_pose", images=True, clip=False, max_episode_steps=steps)
    cfg = GpaynICubEnv(grasp_generator="true_pose", obs_type="pixels_state", episode_length=steps)
    env = make_env(cfg)["gpayn_icub"][0]
    try:
        rec = record_episode(source, ScriptedDemonstrator(), seed=3)
        obs, _ = env.reset(seed=[3])
        assert env.single_observation_space.contains({k: v[0] if k != "pixels" else {"head": v["head"][0]}
                                                      for k, v in obs.items()})
        for frame in rec.frames:
            image = obs["pixels"]["head"][0]
            assert image.dtype == np.uint8 and image.shape == frame[F.IMAGE].shape == (480, 640, 3)
            np.testing.assert_array_equal(image, frame[F.IMAGE])
            policy_obs = preprocess_observation(obs)
            chw = (policy_obs[F.IMAGE][0] * 255).round().byte().permute(1, 2, 0).numpy()
            np.testing.assert_array_equal(chw, frame[F.IMAGE])
            np.testing.assert_array_equal(policy_obs[F.STATE][0].numpy(), frame[F.STATE])
            np.testing.assert_array_equal(policy_obs[F.ENV_STATE][0].numpy(), frame[F.ENV_STATE])
            obs, *_ = env.step(frame[F.ACTION][None])
        assert env.envs[0].render().shape == (480, 640, 3)  # the side camera, for the evaluation videos
    finally:
        env.close()
        source.close()


@pytest.mark.parametrize("obs_type", ["state", "pixels_state"])
def test_policy_features_line_up_with_the_dataset_features(obs_type: str) -> None:
    """What ``make_policy`` derives from the env config is what ``lerobot-train`` derives from a dataset: the same
    keys, types and shapes."""
    env_features = env_to_policy_features(GpaynICubEnv(obs_type=obs_type))
    stored = F.dataset_features(images=obs_type == "pixels_state", clip=False)
    assert env_features == dataset_to_policy_features(stored)
    assert set(env_features) == {F.ACTION, F.STATE, F.ENV_STATE} | ({F.IMAGE} if obs_type != "state" else set())


def test_task_text_is_the_datasets_task() -> None:
    assert task_text("021_bleach_cleanser") == F.task_text("021_bleach_cleanser")


@pytest.mark.parametrize(("option", "match"), [
    ({"object": "nope"}, r"^unknown object \(or a mesh file path\) 'nope'; valid choices: 004_sugar_box, "),
    ({"grasp_generator": "magic"}, r"^unknown grasp_generator 'magic'; valid choices: .*superquadric"),
    ({"obs_type": "pixels"}, r"^unknown obs_type 'pixels'; valid choices: state, pixels_state$"),
    ({"episode_length": 0}, r"^episode_length must be >= 1, got 0$"),
])
def test_bad_options_are_refused_in_one_line_when_the_config_is_built(option: dict, match: str) -> None:
    with pytest.raises(LeRobotEnvError, match=match) as err:
        GpaynICubEnv(**option)
    assert "\n" not in str(err.value)


def test_the_env_constructor_refuses_a_bad_object_in_one_line() -> None:
    with pytest.raises(LeRobotEnvError, match=r"^unknown object \(or a mesh file path\) 'nope'") as err:
        gym.make(LEROBOT_ENV_ID, object="nope")
    assert "\n" not in str(err.value)


def test_lerobot_eval_names_a_bad_object_in_its_last_line() -> None:
    """Stock ``lerobot-eval`` prints a traceback (its CLI, not ours); its last line carries our one-line reason, and
    it stops while parsing, before any policy is loaded."""
    proc = subprocess.run([str(BIN / "lerobot-eval"), "--env.discover_packages_path=envs.lerobot_env",
                           "--env.type=gpayn_icub", "--env.object=nope", "--policy.path=/nonexistent"],
                          capture_output=True, text=True, timeout=300, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert proc.returncode != 0
    last = proc.stderr.strip().splitlines()[-1]
    assert "LeRobotEnvError: unknown object (or a mesh file path) 'nope'; valid choices: 004_sugar_box" in last


@pytest.mark.slow
def test_lerobot_train_and_eval_run_an_act_policy_in_the_icub_world(demos: Path, tmp_path: Path) -> None:
    """A tiny ACT trained for 2 steps by stock ``lerobot-train`` on a gpayn dataset, evaluated in the iCub world
    during training (``--env.type=gpayn_icub --eval_freq``) and then by ``lerobot-eval``: eval_info.json with
    pc_success, one video per episode."""
    env_args = ["--env.discover_packages_path=envs.lerobot_env", "--env.type=gpayn_icub",
                "--env.grasp_generator=true_pose", "--env.episode_length=8"]
    run_env = {**os.environ, "OMP_NUM_THREADS": "1"}
    train = [str(BIN / "lerobot-train"), *env_args, "--policy.type=act", "--dataset.repo_id=local/demos",
             f"--dataset.root={demos}", "--policy.device=cpu", "--policy.push_to_hub=false",
             "--policy.pretrained_backbone_weights=null", "--policy.chunk_size=4", "--policy.n_action_steps=4",
             "--policy.dim_model=32", "--policy.n_heads=2", "--policy.dim_feedforward=64",
             "--policy.n_encoder_layers=1", "--policy.n_decoder_layers=1", "--policy.latent_dim=8", "--steps=2",
             "--batch_size=2", "--num_workers=0", "--save_freq=2", "--eval_freq=2", "--eval.n_episodes=1",
             "--eval.batch_size=1", "--wandb.enable=false", f"--output_dir={tmp_path / 'train'}"]
    proc = subprocess.run(train, capture_output=True, text=True, timeout=600, env=run_env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert list((tmp_path / "train/eval").glob("videos_step_000002/gpayn_icub_0/eval_episode_0.mp4"))
    policy = tmp_path / "train/checkpoints/000002/pretrained_model"
    out = tmp_path / "eval"
    proc = subprocess.run([str(BIN / "lerobot-eval"), *env_args, f"--policy.path={policy}", "--policy.device=cpu",
                           "--eval.n_episodes=2", "--eval.batch_size=1", f"--output_dir={out}"],
                          capture_output=True, text=True, timeout=600, env=run_env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    overall = json.loads((out / "eval_info.json").read_text())["overall"]
    assert overall["n_episodes"] == 2 and 0.0 <= overall["pc_success"] <= 100.0
    assert len(overall["video_paths"]) == 2 and all(Path(p).stat().st_size > 0 for p in overall["video_paths"])
