"""The training loop on non-grasp envs (Pendulum, a diverging env), checkpoints on their own, two env processes."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
import torch

from gpayn_policies.checkpoint import CheckpointError, from_pretrained, save_pretrained
from gpayn_policies.train import main as train_main

from .conftest import TINY

os.environ.setdefault("HF_HUB_OFFLINE", "1")


def test_pendulum_runs_through_the_same_loop(tmp_path: Path) -> None:
    out = tmp_path / "pendulum"
    assert train_main(["--env", "Pendulum-v1", "--method", "sac", "--obs", "state", "--steps", "300", "--eval-every",
                       "300", "--eval-episodes", "2", "--hidden", "32,32", "--batch-size", "32", "--output", str(out),
                       "--budget", "custom"]) == 0
    row = json.loads((out / "metrics.jsonl").read_text().splitlines()[-1])
    assert row["step"] == 300 and row["updates"] == 27 and row["eval_causes"] == "truncated:2"  # from step 32
    assert row["mean_length"] == 200 and row["eval_return"] < 0


def test_diverged_simulation_steps_are_never_stored(tmp_path: Path) -> None:
    from safetensors.torch import load_file

    out = tmp_path / "div"
    assert train_main(["--env", "tests.gpayn_policies.diverging_env:Diverging-v0", "--method", "sac", "--obs", "state",
                       "--steps", "20", "--eval-every", "20", "--eval-episodes", "1", "--hidden", "8,8",
                       "--batch-size", "4", "--output", str(out), "--budget", "custom"]) == 0
    state = load_file((out / "checkpoints" / "last" / "training_state" / "optimizers.safetensors").resolve())
    next_obs = state["buffer.next_obs"]
    assert len(next_obs) == 16  # 20 steps, every 5th diverged
    assert float(next_obs.max()) <= 4.0  # no row bootstraps from the blown-up state


def _random_policy_return(episodes: int, seed: int) -> float:
    import gymnasium as gym

    env = gym.make("Pendulum-v1")
    env.action_space.seed(seed)
    returns = []
    for i in range(episodes):
        env.reset(seed=seed + 10_000 + i)
        total, done = 0.0, False
        while not done:
            _, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    return float(np.mean(returns))


@pytest.mark.slow
def test_sac_learns_pendulum_through_the_training_loop(tmp_path: Path) -> None:
    """2 x 256 nets, one update per step, lr 1e-3 (the RL-zoo Pendulum setting); full: 6000 steps to > -300. The
    learner thread: one round per env step would make every step wait on a hand-over to the learner process.

    GPAYN_REDUCED=1: 3000 steps with 2 x 64 nets, and the deterministic policy must beat a uniform-random one by 400.
    """
    reduced = os.environ.get("GPAYN_REDUCED") == "1"
    steps, hidden = (3000, "64,64") if reduced else (6000, "256,256")
    out = tmp_path / "pendulum"
    config = tmp_path / "pendulum.yaml"
    config.write_text(json.dumps({"sac": {"learning_starts": 500, "target_entropy": None, "critic_lr": 1e-3,
                                          "alpha_lr": 1e-3}}))
    assert train_main(["--config", str(config), "--env", "Pendulum-v1", "--method", "sac", "--obs", "state",
                       "--steps", str(steps), "--eval-every", str(steps), "--eval-episodes", "5", "--hidden",
                       hidden, "--train-freq", "1", "--lr", "1e-3", "--learner", "thread", "--output", str(out),
                       "--budget", "custom"]) == 0
    row = json.loads((out / "metrics.jsonl").read_text().splitlines()[-1])
    assert row["updates"] == steps - 500
    if reduced:
        assert row["eval_return"] > _random_policy_return(5, seed=0) + 400, row["eval_return"]
    else:
        assert row["eval_return"] > -300, row["eval_return"]


def test_save_load_gives_identical_actions_and_strict_refusal(tmp_path: Path) -> None:
    from gpayn_policies.agent import SACAgent
    from gpayn_policies.config import SACConfig

    agent = SACAgent(23, 15, SACConfig(hidden_sizes=(32, 32)), seed=3)
    path = save_pretrained(agent, tmp_path / "ckpt", obs_mode="state", obs_names=["s"] * 23)
    loaded, config = from_pretrained(path)
    obs = torch.randn(64, 23)
    torch.testing.assert_close(agent.act(obs, deterministic=True), loaded.act(obs, deterministic=True))
    assert config["obs_mode"] == "state"
    with pytest.raises(CheckpointError, match="hidden_sizes"):
        from_pretrained(path, expect={"hidden_sizes": (64, 64)})
    cfg = json.loads((path / "config.json").read_text())
    cfg["sac"]["hidden_sizes"] = [16, 16]
    (path / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(CheckpointError, match="wrong shape"):
        from_pretrained(path)


def test_checkpoint_push_pull_through_the_hub(tmp_path: Path, monkeypatch) -> None:
    from gpayn_data import hub
    from gpayn_policies.agent import SACAgent
    from gpayn_policies.config import SACConfig

    monkeypatch.chdir(tmp_path)
    hub_dir = tmp_path / "hub"
    agents = [SACAgent(23, 15, SACConfig(hidden_sizes=(16, 16)), seed=s) for s in (1, 2)]
    for i, agent in enumerate(agents):
        path = save_pretrained(agent, tmp_path / f"ckpt{i}", obs_mode="state", obs_names=["s"] * 23)
        assert hub.push(path, "local/policy", repo_type="model", hub=hub_dir) == f"v{i + 1}"
    obs = torch.randn(8, 23)
    for rev, agent in zip(("v1", "latest"), agents, strict=True):
        loaded, _ = from_pretrained(f"hub:local/policy@{rev}" if rev != "latest" else "hub:local/policy",
                                    hub_dir=hub_dir)
        torch.testing.assert_close(loaded.act(obs, deterministic=True), agent.act(obs, deterministic=True))


def test_two_env_processes_with_auto_reset(tmp_path: Path) -> None:
    out = tmp_path / "vec"
    args = ["--method", "sac", "--steps", "60", "--eval-every", "60", "--output", str(out), "--num-envs", "2", *TINY]
    args[args.index("--max-episode-steps") + 1] = "20"  # several auto-resets in each env process
    assert train_main(args) == 0
    row = json.loads((out / "metrics.jsonl").read_text().splitlines()[-1])
    assert row["step"] == 60 and row["train_episodes"] >= 2  # 30 steps per env, cap 20: >= 1 reset each

