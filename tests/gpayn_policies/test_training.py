"""Warm start from a real collected dataset, the training CLI, checkpoints, cards, evaluation and resume."""

from __future__ import annotations

import json
import os
from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch

from gpayn_policies.buffer import ReplayBuffer
from gpayn_policies.checkpoint import from_pretrained
from gpayn_policies.dataset_buffer import check_dataset, fill_buffer, load_transitions
from gpayn_policies.errors import ReplayBufferError
from gpayn_policies.provenance import read_software
from gpayn_policies.train import main as train_main

from .conftest import TINY

os.environ.setdefault("HF_HUB_OFFLINE", "1")


def test_warm_start_fills_the_buffer_with_every_transition(demos: Path) -> None:
    import pyarrow.parquet as pq

    from envs.observation import observation_spec
    from gpayn_data import episodes
    from gpayn_data import features as F

    batch = load_transitions(demos, mode="state")
    table = pq.read_table(sorted((demos / "data").glob("*/*.parquet"))).to_pandas()
    n = int(episodes(root=demos)["length"].sum())
    assert len(batch) == n == len(table)
    buf = ReplayBuffer(n + 10, 42, 15)
    fill_buffer(buf, batch)
    assert len(buf) == n and buf.num_demos() == n
    record = F.record(np.stack(table[F.STATE].to_numpy()), np.stack(table[F.ENV_STATE].to_numpy()))
    np.testing.assert_allclose(buf.obs[:n].numpy(), observation_spec("state").from_record(record))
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
    info["features"]["observation.state"]["names"] = ["x"] * 32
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
    software = read_software(last / "README.md")  # the versions the run was trained with, read back
    assert software["mujoco"] == mujoco.__version__
    assert software["torch"].split("+")[0] == torch.__version__.split("+")[0]
    assert f"mujoco {mujoco.__version__}" in card
    assert train_main(args) == 2


@pytest.mark.parametrize("method", ["gpayn", "oerld"])
def test_interrupted_and_resumed_run_equals_an_uninterrupted_one(method: str, demos: Path, tmp_path: Path) -> None:
    """Train 60 steps; separately train 30, stop, resume to 60: identical weights, buffer and metrics. The OERLD run
    also keeps an averaged actor, which evaluation acts with and the card names, and runs its updates in the (default)
    learner process; the G-PAYN run in a learner thread, which spares three process start-ups."""
    config = tmp_path / "ema.yaml"
    config.write_text("sac: {actor_ema_tau: 0.1}\n")
    averaged = method == "oerld"
    extra = ["--config", str(config)] if averaged else ["--learner", "thread"]

    def args(out: Path, steps: int) -> list[str]:
        return ["--method", method, "--dataset", "local/sugar", "--dataset-root", str(demos), "--steps", str(steps),
                "--eval-every", "30", "--output", str(out), "--train-freq", "3", *extra, *TINY]

    assert train_main(args(tmp_path / "straight", 60)) == 0
    assert train_main(args(tmp_path / "resumed", 30)) == 0
    assert train_main([*args(tmp_path / "resumed", 60), "--resume"]) == 0
    a, _ = from_pretrained(tmp_path / "straight")
    b, _ = from_pretrained(tmp_path / "resumed")
    assert (a.actor_ema is not None) == (method == "oerld")
    for name in ("actor", "critic", "critic_target") + (("actor_ema",) if averaged else ()):
        for (k, x), y in zip(getattr(a, name).state_dict().items(), getattr(b, name).state_dict().values(),
                             strict=True):
            assert torch.equal(x, y), f"{name}.{k}"
    if averaged:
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




def test_fast_resets_change_nothing_but_where_resets_run(demos: Path, tmp_path: Path) -> None:
    """The prefetching helper and the evaluation memo (default) against computing every reset: same weights, same
    metrics; the fast run's metrics count the resets the helper prefetched."""
    def args(out: Path) -> list[str]:
        return ["--method", "gpayn", "--dataset", "local/sugar", "--dataset-root", str(demos), "--steps", "60",
                "--eval-every", "30", "--output", str(out), "--train-freq", "3", "--learner", "thread", *TINY,
                "--max-episode-steps", "12", "--eval-episodes", "2"]

    assert train_main(args(tmp_path / "fast")) == 0
    assert train_main([*args(tmp_path / "plain"), "--no-fast-resets"]) == 0
    a, _ = from_pretrained(tmp_path / "fast")
    b, _ = from_pretrained(tmp_path / "plain")
    for (k, x), y in zip(a.actor.state_dict().items(), b.actor.state_dict().values(), strict=True):
        assert torch.equal(x, y), k
    rows = [[json.loads(x) for x in (tmp_path / r / "metrics.jsonl").read_text().splitlines()]
            for r in ("fast", "plain")]
    keys = ("step", "updates", "success_rate", "eval_return", "train_episodes", "critic_loss")
    assert [[r[k] for k in keys] for r in rows[0]] == [[r[k] for k in keys] for r in rows[1]]
    assert rows[0][-1]["train_episodes"] >= 4 and rows[0][-1]["resets_prefetched"] >= 2
    assert "resets_prefetched" not in rows[1][-1]
