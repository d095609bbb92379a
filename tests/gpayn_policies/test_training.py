"""Warm start from a real collected dataset, the training CLI, checkpoints, cards, evaluation and resume."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
import torch

from gpayn_data.collect import main as collect
from gpayn_policies.buffer import ReplayBuffer
from gpayn_policies.checkpoint import CheckpointError, from_pretrained, save_pretrained
from gpayn_policies.dataset_buffer import check_dataset, fill_buffer, load_transitions
from gpayn_policies.errors import ReplayBufferError
from gpayn_policies.train import main as train_main

os.environ.setdefault("HF_HUB_OFFLINE", "1")
TINY = ["--obs", "state", "--hidden", "32,32", "--batch-size", "32", "--budget", "cpu", "--eval-episodes", "1",
        "--max-episode-steps", "150", "--generator", "true_pose"]


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("demos") / "sugar"
    assert collect(["--repo", "local/sugar", "--root", str(root), "--generator", "true_pose", "--episodes", "2"]) == 0
    return root


def test_warm_start_fills_the_buffer_with_every_transition(demos: Path) -> None:
    import pyarrow.parquet as pq

    from gpayn_data import episodes
    from gpayn_data import features as F

    batch = load_transitions(demos, mode="state")
    table = pq.read_table(sorted((demos / "data").glob("*/*.parquet"))).to_pandas()
    n = int(episodes(root=demos)["length"].sum())
    assert len(batch) == n == len(table)
    buf = ReplayBuffer(n + 10, 23, 15)
    fill_buffer(buf, batch)
    assert len(buf) == n and buf.num_demos() == n
    np.testing.assert_allclose(buf.obs[:n].numpy(), F.policy_state(np.stack(table[F.STATE].to_numpy()),
                                                                   np.stack(table[F.ENV_STATE].to_numpy())))
    np.testing.assert_allclose(buf.action[:n].numpy(), np.stack(table[F.ACTION].to_numpy()))
    # next observation of a non-final frame = the following frame's observation
    np.testing.assert_allclose(buf.next_obs[0].numpy(), buf.obs[1].numpy())
    assert int(buf.terminated[:n].sum()) + int(buf.truncated[:n].sum()) == 2  # one end per episode
    assert buf.action[:n].abs().max() <= 1.0


def test_dataset_contract_mismatch_is_a_clear_error(demos: Path, tmp_path: Path) -> None:
    import shutil

    bad = tmp_path / "bad"
    shutil.copytree(demos, bad)
    info = json.loads((bad / "meta/info.json").read_text())
    info["features"]["observation.state"]["names"] = ["x"] * 23
    info["fps"] = 10
    (bad / "meta/info.json").write_text(json.dumps(info))
    with pytest.raises(ReplayBufferError, match="fps 10.*layout"):
        check_dataset(bad, "state")
    with pytest.raises(ReplayBufferError, match="--clip"):
        check_dataset(demos, "vision")


@pytest.mark.parametrize("method", ["gpayn", "sac", "oerld", "awac"])
def test_every_method_trains_through_the_cli_loop(method: str, demos: Path, tmp_path: Path) -> None:
    out = tmp_path / method
    args = ["--method", method, "--steps", "40", "--eval-every", "40", "--output", str(out), "--train-freq", "5",
            *TINY]
    if method != "sac":
        args += ["--dataset", "local/sugar", "--dataset-root", str(demos)]
    if method == "awac":
        args += ["--offline-steps", "3"]
    assert train_main(args) == 0
    row = json.loads((out / "metrics.jsonl").read_text().splitlines()[-1])
    # every 5 steps once the agent buffer holds a batch (32 rows; SAC and OERLD start it empty); AWAC: + offline
    expected_updates = {"sac": 2, "oerld": 2, "awac": 3 + 8}.get(method, 8)
    assert row["step"] == 40 and row["updates"] == expected_updates
    card = ((out / "checkpoints" / "last") / "README.md").read_text()
    assert f"method: \"{method}\"" in card and "gradient step every 5 env steps" in card
    if method == "oerld":
        assert "bc_loss" in row and "q_filter_rate" in row


def test_train_cli_writes_checkpoints_cards_and_refuses_to_overwrite(demos: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ["--method", "gpayn", "--dataset", "local/sugar", "--dataset-root", str(demos), "--steps", "60",
            "--eval-every", "30", "--output", str(out), *TINY]
    assert train_main(args) == 0
    last = (out / "checkpoints" / "last").resolve()
    assert last.name == "000000060"
    for f in ("model.safetensors", "config.json", "train_config.json", "README.md", "learning_curve.png"):
        assert (last / f).is_file(), f
    rows = [json.loads(x) for x in (out / "metrics.jsonl").read_text().splitlines()]
    assert [r["step"] for r in rows] == [30, 60]
    card = (last / "README.md").read_text()
    assert "success_rate: " + json.dumps(rows[-1]["success_rate"]) in card and "CPU budget" in card
    assert "local/sugar" in card and "env_steps: 60" in card
    assert "| entropy temperature | initial 1, target entropy -15.0, learned |" in card
    assert "| matmul precision | fp32 (configured `fp32`) |" in card
    assert train_main(args) == 2


@pytest.mark.parametrize("method", ["gpayn", "oerld"])
def test_interrupted_and_resumed_run_equals_an_uninterrupted_one(method: str, demos: Path, tmp_path: Path) -> None:
    """Train 60 steps; separately train 30, stop, resume to 60: identical weights, buffer and metrics. The OERLD run
    also keeps an averaged actor, which evaluation acts with and the card names."""
    config = tmp_path / "ema.yaml"
    config.write_text("sac: {actor_ema_tau: 0.1}\n")
    ema = ["--config", str(config)] if method == "oerld" else []

    def args(out: Path, steps: int) -> list[str]:
        return ["--method", method, "--dataset", "local/sugar", "--dataset-root", str(demos), "--steps", str(steps),
                "--eval-every", "30", "--output", str(out), "--train-freq", "3", *ema, *TINY]

    assert train_main(args(tmp_path / "straight", 60)) == 0
    assert train_main(args(tmp_path / "resumed", 30)) == 0
    assert train_main([*args(tmp_path / "resumed", 60), "--resume"]) == 0
    a, _ = from_pretrained(tmp_path / "straight")
    b, _ = from_pretrained(tmp_path / "resumed")
    assert (a.actor_ema is not None) == (method == "oerld")
    for name in ("actor", "critic", "critic_target") + (("actor_ema",) if ema else ()):
        for (k, x), y in zip(getattr(a, name).state_dict().items(), getattr(b, name).state_dict().values(),
                             strict=True):
            assert torch.equal(x, y), f"{name}.{k}"
    if ema:
        assert not torch.equal(a.actor_ema.head.weight, a.actor.head.weight)
        assert "averaged (Polyak, tau 0.1 per update)" in (tmp_path / "straight/checkpoints/last/README.md").read_text()
    rows = [[json.loads(x) for x in (tmp_path / r / "metrics.jsonl").read_text().splitlines()]
            for r in ("straight", "resumed")]
    keys = ("step", "updates", "success_rate", "eval_return", "critic_loss", "actor_loss")
    assert [[r.get(k) for k in keys] for r in rows[0]] == [[r.get(k) for k in keys] for r in rows[1]]
    assert rows[0][-1]["updates"] > 0


@pytest.mark.parametrize(("argv", "needle"), [
    (["--method", "gpayn"], "--dataset"),
    (["--method", "magic"], "method"),
    (["--method", "sac", "--steps", "0"], "steps"),
    (["--config", "/nonexistent.yaml"], "not found"),
])
def test_train_cli_bad_input_exits_2(argv: list[str], needle: str, capsys, tmp_path: Path) -> None:
    assert train_main([*argv, "--output", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]


def test_pendulum_runs_through_the_same_loop(tmp_path: Path) -> None:
    out = tmp_path / "pendulum"
    assert train_main(["--env", "Pendulum-v1", "--method", "sac", "--obs", "state", "--steps", "300", "--eval-every",
                       "300", "--eval-episodes", "2", "--hidden", "32,32", "--batch-size", "32", "--output", str(out),
                       "--budget", "custom"]) == 0
    row = json.loads((out / "metrics.jsonl").read_text().splitlines()[-1])
    assert row["step"] == 300 and row["updates"] == 27 and row["eval_causes"] == "truncated:2"  # from step 32
    assert row["mean_length"] == 200 and row["eval_return"] < 0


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


def test_evaluate_cli(demos: Path, tmp_path: Path, capsys) -> None:
    from gpayn_policies.evaluate import main as evaluate_main

    out = tmp_path / "run"
    assert train_main(["--method", "sac", "--steps", "20", "--eval-every", "20", "--output", str(out), *TINY]) == 0
    assert evaluate_main([str(out), "--episodes", "2", "--out", str(tmp_path / "ev")]) == 0
    summary = json.loads((tmp_path / "ev" / "summary.json").read_text())
    assert summary["episodes"] == 2 and 0.0 <= summary["success_rate"] <= 1.0
    assert (tmp_path / "ev" / "episode_strip.png").is_file()
    assert evaluate_main([str(tmp_path / "nothing")]) == 2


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


def test_warm_start_drops_the_last_frame_of_a_diverged_episode(demos: Path, tmp_path: Path) -> None:
    import shutil

    import pyarrow as pa
    import pyarrow.parquet as pq

    bad = tmp_path / "diverged"
    shutil.copytree(demos, bad)
    for f in sorted((bad / "meta/episodes").glob("*/*.parquet")):  # the cause is stored once per episode
        table = pq.read_table(f)
        cause = ["sim_unstable" if e == 0 else c for e, c in zip(table.column("episode_index").to_pylist(),
                                                                  table.column("gpayn/cause").to_pylist(),
                                                                  strict=True)]
        table = table.set_column(table.schema.get_field_index("gpayn/cause"), "gpayn/cause", pa.array(cause))
        pq.write_table(table, f)
    files = sorted((bad / "data").glob("*/*.parquet"))
    full, dropped = load_transitions(demos), load_transitions(bad)
    assert len(dropped) == len(full) - 1
    n0 = int(pq.read_table(files, columns=["episode_index"]).column("episode_index").to_numpy().tolist().count(0))
    torch.testing.assert_close(dropped.obs[: n0 - 1], full.obs[: n0 - 1])
    torch.testing.assert_close(dropped.obs[n0 - 1:], full.obs[n0:])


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
    """2 x 256 nets, one update per step, lr 1e-3 (the RL-zoo Pendulum setting); full: 6000 steps to > -300.

    GPAYN_REDUCED=1: 3000 steps, and the deterministic policy must beat a uniform-random one by 400.
    """
    reduced = os.environ.get("GPAYN_REDUCED") == "1"
    steps = 3000 if reduced else 6000
    out = tmp_path / "pendulum"
    config = tmp_path / "pendulum.yaml"
    config.write_text(json.dumps({"sac": {"learning_starts": 500, "target_entropy": None, "critic_lr": 1e-3,
                                          "alpha_lr": 1e-3}}))
    assert train_main(["--config", str(config), "--env", "Pendulum-v1", "--method", "sac", "--obs", "state",
                       "--steps", str(steps), "--eval-every", str(steps), "--eval-episodes", "5", "--hidden",
                       "256,256", "--train-freq", "1", "--lr", "1e-3", "--output", str(out),
                       "--budget", "custom"]) == 0
    row = json.loads((out / "metrics.jsonl").read_text().splitlines()[-1])
    assert row["updates"] == steps - 500
    if reduced:
        assert row["eval_return"] > _random_policy_return(5, seed=0) + 400, row["eval_return"]
    else:
        assert row["eval_return"] > -300, row["eval_return"]


def test_diagnose_reports_outcomes_drift_and_actions(demos: Path, tmp_path: Path, capsys) -> None:
    from gpayn_policies.diagnose import main as diagnose

    out = tmp_path / "run"
    assert train_main(["--method", "gpayn", "--dataset", "local/sugar", "--dataset-root", str(demos), "--steps", "20",
                       "--eval-every", "20", "--eval-episodes", "1", "--output", str(out), *TINY]) == 0
    report = tmp_path / "diag.json"
    assert diagnose([str(out / "checkpoints" / "last"), "--episodes", "1", "--dataset", str(demos),
                     "--json", str(report)]) == 0
    text = capsys.readouterr().out
    assert "arm still on" in text and "target moved" in text
    (row,) = json.loads(report.read_text()).values()
    assert row[0]["cause"] in {"ik_failure", "timeout", "moved_object", "fell", "success"}
    assert len(row[0]["mean_abs_action"]) == 15 and len(row[0]["drift_m"]) == 3
    assert diagnose([str(tmp_path)]) == 2  # not a checkpoint folder


def test_final_evaluation_videos_are_written_and_linked_from_the_card(demos: Path, tmp_path: Path) -> None:
    import av

    out = tmp_path / "run"
    assert train_main(["--method", "sac", "--steps", "20", "--eval-every", "20", "--eval-episodes", "2",
                       "--output", str(out), "--eval-videos", "final", *TINY]) == 0
    ckpt = (out / "checkpoints" / "last").resolve()
    videos = sorted((ckpt / "videos").glob("*.mp4"))
    assert videos and all(v.name.startswith(("success_seed", "failure_seed")) for v in videos)
    card = (ckpt / "README.md").read_text()
    assert all(f"videos/{v.name}" in card for v in videos)
    with av.open(str(videos[0])) as c:
        assert sum(1 for _ in c.decode(c.streams.video[0])) > 1
    from gpayn_policies.evaluate import main as evaluate

    assert evaluate([str(ckpt), "--episodes", "2", "--no-strip", "--video", "--out", str(tmp_path / "ev")]) == 0
    assert sorted(p.name for p in (tmp_path / "ev" / "videos").glob("*.mp4"))


def test_without_rotation_the_policy_has_a_12_d_action_and_the_demos_fit(demos: Path, tmp_path: Path) -> None:
    out = tmp_path / "norot"
    assert train_main(["--method", "gpayn", "--dataset", "local/sugar", "--dataset-root", str(demos), "--steps", "20",
                       "--eval-every", "20", "--eval-episodes", "1", "--output", str(out), "--no-rotation",
                       "--eval-videos", "final", *TINY]) == 0
    agent, config = from_pretrained(out / "checkpoints" / "last")
    assert config["action_dim"] == 12
    assert json.loads((out / "train_config.json").read_text())["rotation"] is False
    assert list((out / "checkpoints" / "last" / "videos").glob("*.mp4"))  # replayed with the 12-D actions
