"""Vision path: batched CLIP/Flare across envs equals the env's own encoding, the dataset's Flare rebuild equals
the env's, and a tiny vision-mode G-PAYN run trains and checkpoints on the CPU."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from envs import ICubGraspEnv
from envs.make import vector_env
from envs.observation import observation_spec
from envs.perception.flare import EMBED_DIM, flare_from_episode_embeddings
from gpayn_policies.policy_obs import PolicyObservation

os.environ.setdefault("HF_HUB_OFFLINE", "1")
STEPS = 4


@pytest.fixture(scope="module")
def env_rollout():
    """Flat vision observations of one episode as the env encodes them itself (CLIP inside the env)."""
    env = ICubGraspEnv(obs_mode="vision", grasp_generator="true_pose")
    spec = observation_spec("vision")
    obs, _ = env.reset(seed=3)
    flats = [spec.flatten(obs)]
    for _ in range(STEPS):
        obs = env.step(np.full(15, 0.2, np.float32))[0]
        flats.append(spec.flatten(obs))
    yield env, np.stack(flats)
    env.close()


@pytest.mark.render
def test_batched_clip_outside_the_envs_equals_the_envs_own_encoding(env_rollout) -> None:
    env, expected = env_rollout
    vec = vector_env("gpayn/ICubGrasp-v0", 2, processes=False, autoreset=True, obs_mode="vision",
                     grasp_generator="true_pose", encode_clip=False)
    conv = PolicyObservation(observation_spec("vision"), env.clip)  # the same CLIP weights
    raw, _ = vec.reset(seed=[3, 3])
    flats = [conv.reset(raw)]
    for _ in range(STEPS):
        raw, _, term, trunc, info = vec.step(np.full((2, 15), 0.2, np.float32))
        flats.append(conv.step(raw, term | trunc, info.get("final_obs"))[0])
    vec.close()
    got = np.stack(flats)  # (steps, envs, dim): both envs ran the same seed
    np.testing.assert_allclose(got[:, 0], expected, atol=1e-3)
    np.testing.assert_allclose(got[:, 1], expected, atol=1e-3)


@pytest.mark.render
def test_flare_rebuilt_from_stored_embeddings_equals_the_envs(env_rollout) -> None:
    _, expected = env_rollout
    flare = slice(23, None)
    embeddings = expected[:, flare][:, -EMBED_DIM:]  # what a --clip dataset stores per frame
    start = np.zeros(len(expected), dtype=bool)
    start[0] = True
    np.testing.assert_array_equal(flare_from_episode_embeddings(embeddings, start), expected[:, flare])


@pytest.mark.render
@pytest.mark.slow
def test_tiny_vision_gpayn_run_trains_and_checkpoints(tmp_path: Path) -> None:
    from gpayn_data.collect import main as collect
    from gpayn_policies.checkpoint import from_pretrained
    from gpayn_policies.train import main as train

    root = tmp_path / "clip_demos"
    assert collect(["--repo", "local/clip", "--root", str(root), "--generator", "true_pose", "--episodes", "1",
                    "--clip", "--max-episode-steps", "24"]) == 0
    out = tmp_path / "run"
    assert train(["--method", "gpayn", "--obs", "vision", "--dataset", "local/clip", "--dataset-root", str(root),
                  "--generator", "true_pose", "--steps", "12", "--eval-every", "12", "--eval-episodes", "1",
                  "--max-episode-steps", "8", "--hidden", "16,16", "--batch-size", "16", "--train-freq", "4",
                  "--buffer-size", "1000",
                  "--output", str(out), "--budget", "custom"]) == 0
    row = json.loads((out / "metrics.jsonl").read_text().splitlines()[-1])
    assert row["step"] == 12 and row["updates"] == 3 and row["mean_length"] == 8
    agent, config = from_pretrained(out)
    assert config["obs_mode"] == "vision" and agent.obs_dim == 23 + 2560
