"""The behaviour-cloning baselines (``gpayn_policies.bc_baselines``): stock lerobot-train and lerobot-eval, run on a
gpayn dataset, give a run folder in the RL runs' layout, and lerobot-eval's episodes are our evaluation states."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from gpayn_policies.bc_baselines import (
    ACTBaseline,
    BCRunError,
    DiffusionBaseline,
    eval_command,
    main,
    metrics_row,
    run_bc,
    train_command,
)
from gpayn_policies.evaluation import EVAL_SEED_BASE, wilson_interval

os.environ.setdefault("HF_HUB_OFFLINE", "1")
TINY = {"act": ACTBaseline(steps=2, batch_size=2, dim_model=32, n_heads=2, dim_feedforward=64, n_encoder_layers=1,
                           n_vae_encoder_layers=1, latent_dim=8, chunk_size=4, n_action_steps=4),
        "diffusion": DiffusionBaseline(steps=2, batch_size=2, down_dims=(16, 32), diffusion_step_embed_dim=16,
                                       horizon=8, n_action_steps=4, num_inference_steps=2)}
"""Networks of a few thousand parameters: the run's plumbing, not its learning, is under test."""
EPISODES, EPISODE_STEPS = 2, 5


# --- lerobot-eval's episodes are our evaluation states ----------------------------------------------------------------
def test_episode_k_under_lerobot_starts_from_our_evaluation_state_k() -> None:
    """LeRobot's own env factory (the vector env lerobot-eval steps), reset with seed EVAL_SEED_BASE + k as
    ``eval_policy(start_seed=EVAL_SEED_BASE)`` does at batch size 1, feeds the policy the very first observation
    (and object pose) that our evaluation's env has for state k. That lerobot-eval resets episode k with that seed
    is checked on the real CLI's logged seeds (``test_a_tiny_run_...`` below)."""
    from lerobot.envs.factory import make_env
    from lerobot.envs.utils import preprocess_observation

    from envs import ENV_ID
    from envs.lerobot_env import GpaynICubEnv
    from envs.make import vector_env
    from envs.observation import ROBOT_FIELDS, WORLD_FIELDS
    from gpayn_data import features as F

    cfg = GpaynICubEnv(object="004_sugar_box", grasp_generator="true_pose", episode_length=EPISODE_STEPS, videos=False)
    theirs = make_env(cfg, n_envs=1)["gpayn_icub"][0]
    # our evaluation's envs: no autoreset, remembered resets (gpayn_policies.trainer.make_envs)
    ours = vector_env(ENV_ID, 1, processes=False, autoreset=False, object="004_sugar_box", grasp_generator="true_pose",
                      obs_mode="state", max_episode_steps=EPISODE_STEPS, render_mode=None, memo_resets=True)
    try:
        for k in range(EPISODES):
            seed = EVAL_SEED_BASE + k
            obs, info = theirs.reset(seed=[seed])
            raw, our_info = ours.reset(seed=[seed])
            policy_obs = preprocess_observation(obs)
            np.testing.assert_array_equal(policy_obs[F.STATE][0].numpy(),
                                          np.concatenate([raw[f.key][0] for f in ROBOT_FIELDS]).astype(np.float32))
            np.testing.assert_array_equal(policy_obs[F.ENV_STATE][0].numpy(),
                                          np.concatenate([raw[f.key][0] for f in WORLD_FIELDS]).astype(np.float32))
            np.testing.assert_array_equal(info["object_init_pose"], our_info["object_init_pose"])
        assert not np.array_equal(theirs.reset(seed=[EVAL_SEED_BASE])[1]["object_init_pose"],
                                  theirs.reset(seed=[EVAL_SEED_BASE + 1])[1]["object_init_pose"])
    finally:
        theirs.close()
        ours.close()


# --- metrics rows -------------------------------------------------------------------------------------------------
def _fake_eval(folder: Path, successes: list[bool], seeds: list[int], lengths: list[int]) -> Path:
    folder.mkdir(parents=True)
    info = {"per_task": [{"task_group": "gpayn_icub", "task_id": 0,
                          "metrics": {"successes": successes, "sum_rewards": [1.0] * len(successes)}}],
            "overall": {"eval_s": 3.0}}
    (folder / "eval_info.json").write_text(json.dumps(info))
    causes = ["success" if s else "ik_failure" for s in successes]
    (folder / "episodes.jsonl").write_text("".join(
        json.dumps({"seed": s, "length": n, "return": 1.0, "success": ok, "cause": c}) + "\n"
        for s, n, ok, c in zip(seeds, lengths, successes, causes, strict=True)))
    return folder


def test_a_metrics_row_has_the_rl_runs_keys_and_our_wilson_interval(tmp_path: Path) -> None:
    seeds = [EVAL_SEED_BASE + k for k in range(3)]
    row = metrics_row(500, _fake_eval(tmp_path / "e", [True, False, True], seeds, [10, 20, 30]), 3)
    assert (row["ci_low"], row["ci_high"]) == wilson_interval(2, 3)
    assert row["success_rate"] == pytest.approx(2 / 3) and row["eval_states"] == "101"
    assert row["mean_length"] == 20 and row["mean_steps_to_success"] == 20
    assert row["eval_causes"] == "ik_failure:1 success:2" and row["step"] == 500 and row["eval_return"] == 1.0


@pytest.mark.parametrize(("seeds", "successes", "match"), [
    ([EVAL_SEED_BASE + 1, EVAL_SEED_BASE], [True, False], "did not run the evaluation states"),
    ([EVAL_SEED_BASE, EVAL_SEED_BASE + 1], [True], "did not run the evaluation states"),
])
def test_a_lerobot_eval_on_other_states_is_refused(tmp_path: Path, seeds: list[int], successes: list[bool],
                                                    match: str) -> None:
    folder = _fake_eval(tmp_path / "e", successes, seeds[: len(successes)], [5] * len(successes))
    if len(successes) < len(seeds):
        with (folder / "episodes.jsonl").open("a") as f:
            f.write(json.dumps({"seed": seeds[-1], "length": 5, "return": 0, "success": False, "cause": "x"}) + "\n")
    with pytest.raises(BCRunError, match=match):
        metrics_row(1, folder, 2)


def test_the_commands_are_the_stock_clis_with_our_overrides(tmp_path: Path) -> None:
    train = train_command("diffusion", DiffusionBaseline(), tmp_path / "ds", 3, 800, tmp_path / "t")
    assert Path(train[0]).name == "lerobot-train" and "--policy.type=diffusion" in train
    assert {"--policy.down_dims=[64,128,256]", "--policy.noise_scheduler_type=DDIM", "--policy.num_inference_steps=10",
            "--save_freq=800", "--seed=3", "--steps=1500", "--batch_size=16", "--policy.push_to_hub=false",
            "--eval_freq=0"} <= set(train)
    act = train_command("act", ACTBaseline(), tmp_path / "ds", 0, 800, tmp_path / "t")
    assert {"--policy.chunk_size=20", "--policy.n_action_steps=10", "--policy.dim_model=256"} <= set(act)
    ev = eval_command(tmp_path / "p", "004_sugar_box", "vgn", 20, 1000, tmp_path / "e")
    assert Path(ev[0]).name == "lerobot-eval"
    assert {f"--seed={EVAL_SEED_BASE}", "--eval.batch_size=1", "--eval.n_episodes=20", "--env.videos=false",
            "--env.grasp_generator=vgn", "--env.episode_length=1000"} <= set(ev)


# --- bad input: one line, exit 2 ----------------------------------------------------------------------------------
def _cli(root: Path | str, out: Path, *extra: str) -> list[str]:
    return ["--policy", "act", "--object", "004_sugar_box", "--generator", "true_pose", "--dataset-root", str(root),
            "--out", str(out), *extra]


def _one_line_exit_2(argv: list[str], capsys: pytest.CaptureFixture, match: str) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and match in err, err


def test_an_unknown_policy_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    argv = _cli(tmp_path, tmp_path / "out")
    argv[1] = "vqbet"
    _one_line_exit_2(argv, capsys, "unknown policy 'vqbet'; valid choices: act, diffusion")


def test_a_missing_dataset_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    _one_line_exit_2(_cli(tmp_path / "nope", tmp_path / "out"), capsys, "no LeRobot dataset at")
    assert not (tmp_path / "out").exists()


def test_an_existing_run_is_not_overwritten(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """Checked before the dataset, so no dataset is needed here; another file (the experiment's config) is no run."""
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "metrics.jsonl").write_text("{}\n")
    _one_line_exit_2(_cli(tmp_path, tmp_path / "out"), capsys, "already holds a run; pass --resume to continue it")
    _one_line_exit_2(_cli(tmp_path, tmp_path / "other", "--resume"), capsys, "nothing to resume in")
    _one_line_exit_2(_cli(tmp_path, tmp_path / "x", "--steps", "0"), capsys, "steps must be >= 1, got 0")
    (tmp_path / "exp").mkdir()
    (tmp_path / "exp" / "experiment_train.yaml").write_text("method: act\n")
    _one_line_exit_2(_cli(tmp_path / "nope", tmp_path / "exp"), capsys, "no LeRobot dataset at")  # got past --out


# --- tiny real runs -----------------------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("policy", ["act", "diffusion"])
def test_a_tiny_run_writes_our_run_folder_with_rows_of_the_evaluation_states(policy: str, demos: Path,
                                                                             tmp_path: Path) -> None:
    """2 gradient steps, a checkpoint after each, each evaluated by lerobot-eval on 2 states of 5 steps."""
    from gpayn_policies.provenance import read_software
    from gpayn_policies.results import build_results

    out = tmp_path / policy
    last = run_bc(policy, "004_sugar_box", "true_pose", demos, 0, out, eval_every=1, eval_episodes=EPISODES,
                  max_episode_steps=EPISODE_STEPS, config=TINY[policy])
    assert last == out / "checkpoints" / "000002" and (out / "checkpoints" / "last").resolve() == last.resolve()
    rows = [json.loads(x) for x in (out / "metrics.jsonl").read_text().splitlines()]
    assert [r["step"] for r in rows] == [1, 2]
    for r in rows:
        eval_dir = out / "checkpoints" / f"{r['step']:06d}" / "eval"
        info = json.loads((eval_dir / "eval_info.json").read_text())["per_task"][0]["metrics"]
        logged = [json.loads(x) for x in (eval_dir / "episodes.jsonl").read_text().splitlines()]
        assert [e["seed"] for e in logged] == [EVAL_SEED_BASE + k for k in range(EPISODES)]  # the real CLI's seeds
        assert r["eval_states"] == "".join("1" if s else "0" for s in info["successes"])
        assert len(r["eval_states"]) == EPISODES and r["mean_length"] == np.mean([e["length"] for e in logged])
        assert sum(int(n) for n in [c.split(":")[1] for c in r["eval_causes"].split()]) == EPISODES
    card = last / "README.md"
    assert read_software(card) is not None and f"# {policy} (behaviour cloning)" in card.read_text()
    assert (last / "pretrained_model" / "model.safetensors").is_file()
    results = build_results({policy: {0: rows}}, 1.0, 600.0, "cpu")  # what the experiment's report makes of it
    assert results["methods"][policy]["summary"]["seeds"] == 1
    assert run_bc(policy, "004_sugar_box", "true_pose", demos, 0, out, eval_every=1, eval_episodes=EPISODES,
                  max_episode_steps=EPISODE_STEPS, config=TINY[policy], resume=True) == last  # nothing left to do
    assert len((out / "metrics.jsonl").read_text().splitlines()) == 2
