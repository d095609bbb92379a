"""The SAC core's data levers (issue 26): ``demo_fraction``, kept demos, ``n_step`` and ``offline_updates``.

Real buffers, agents and runs throughout; the hand-built buffer's rewards are powers of 1/2 apart so that every
n-step sum is exact in float32.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import pytest
import torch

from gpayn_policies import methods
from gpayn_policies.agent import SACAgent
from gpayn_policies.buffer import Batch, ReplayBuffer
from gpayn_policies.errors import PolicyConfigError
from gpayn_policies.learner import _pack, _unpack
from gpayn_policies.methods.sac import critic_target
from gpayn_policies.run import Run
from gpayn_policies.train_config import TrainConfig

from .conftest import TINY

os.environ.setdefault("HF_HUB_OFFLINE", "1")

OBS, ACT = 4, 2


def _episode(n: int, seed: int, *, demo: bool, terminated_at: int | None = None) -> Batch:
    """``n`` chained transitions of one episode (each next_obs is the next row's obs), truncated at its end."""
    g = torch.Generator().manual_seed(seed)
    states = torch.randn(n + 1, OBS, generator=g)
    terminated = torch.zeros(n, dtype=torch.bool)
    truncated = torch.zeros(n, dtype=torch.bool)
    if terminated_at is None:
        truncated[-1] = True
    else:
        terminated[terminated_at] = True
    return Batch(states[:-1], torch.rand(n, ACT, generator=g) * 2 - 1, torch.randn(n, generator=g), states[1:],
                 terminated, truncated, torch.full((n,), demo))


def _add(buffer: ReplayBuffer, rows: Batch) -> None:
    buffer.add_batch(rows.obs, rows.action, rows.reward, rows.next_obs, rows.terminated, rows.truncated)


def _run(method: str, tmp_path: Path, **sac: object) -> Run:
    cfg = TrainConfig(method={"name": method, "hidden_sizes": (16, 16), "batch_size": 16, "buffer_size": 200, **sac},
                      env="Pendulum-v1", dataset_root=str(tmp_path / "unused"), output=str(tmp_path))
    return Run(cfg, OBS, ACT, [f"o{i}" for i in range(OBS)])


def _weights(agent: SACAgent) -> list[torch.Tensor]:
    return [p.detach().clone() for m in (agent.actor, agent.critic) for p in m.parameters()]


# --- demo_fraction and kept demos ------------------------------------------------------------------------------------
def test_demo_fraction_draws_an_exact_share_of_every_batch_from_the_kept_demos(tmp_path: Path) -> None:
    run = _run("gpayn", tmp_path, demo_fraction=0.25, demo_replacement="keep_demos")
    assert run.method.demo_rows == 4 and run.buffer.keep_demos
    run.place_demos(_episode(50, 0, demo=True), {})
    _add(run.buffer, _episode(30, 1, demo=False))
    for _ in range(20):
        batch, demo_batch = run.sample()
        assert demo_batch is None and len(batch) == 16
        assert batch.is_demo.tolist() == [False] * 12 + [True] * 4  # online rows first, exactly 4 demo rows
    uniform = _run("gpayn", tmp_path / "uniform", demo_replacement="keep_demos")
    uniform.place_demos(_episode(50, 0, demo=True), {})
    _add(uniform.buffer, _episode(30, 1, demo=False))
    counts = {int(uniform.sample()[0].is_demo.sum()) for _ in range(20)}
    assert len(counts) > 1  # None keeps uniform sampling over the one buffer: the demo count varies


def test_before_enough_online_rows_the_batch_fills_up_from_the_demos() -> None:
    buffer = ReplayBuffer(100, OBS, ACT, keep_demos=True)
    buffer.extend(_episode(40, 0, demo=True))
    g = torch.Generator().manual_seed(0)
    assert bool(buffer.sample(16, g, demo_rows=4).is_demo.all())  # no online row yet: demos only (offline start)
    _add(buffer, _episode(5, 1, demo=False))
    assert int(buffer.sample(16, g, demo_rows=4).is_demo.sum()) == 11  # one draw per stored online row
    _add(buffer, _episode(20, 2, demo=False))
    assert int(buffer.sample(16, g, demo_rows=4).is_demo.sum()) == 4


def test_kept_demos_survive_many_online_writes_and_stay_in_every_batch(tmp_path: Path) -> None:
    run = _run("gpayn", tmp_path, demo_fraction=0.5, demo_replacement="keep_demos", buffer_size=60)
    demos = _episode(20, 0, demo=True)
    run.place_demos(demos, {})
    for i in range(30):  # 600 online rows through a 40-row online ring
        _add(run.buffer, _episode(20, 100 + i, demo=False))
    assert run.buffer.num_demos() == 20 and len(run.buffer) == 60
    torch.testing.assert_close(run.buffer.obs[:20], demos.obs, rtol=0, atol=0)
    torch.testing.assert_close(run.buffer.reward[:20], demos.reward, rtol=0, atol=0)
    batch, _ = run.sample()
    assert int(batch.is_demo.sum()) == 8
    assert set(batch.reward[batch.is_demo].tolist()) <= set(demos.reward.tolist())


def test_demo_fraction_and_offline_updates_refuse_what_they_cannot_mean() -> None:
    cases = {
        "set demo_replacement: keep_demos too": ("gpayn", {"demo_fraction": 0.5}),
        "'sac' uses no demonstrations": ("sac", {"demo_fraction": 0.5}),
        "'oerld' draws its demo rows from a separate buffer": ("oerld", {"demo_fraction": 0.5}),
        r"demo_fraction must be None \(uniform sampling\) or in \(0, 1\), got 1.0": ("awac", {"demo_fraction": 1.0}),
        "leaves 0 demo rows": ("awac", {"demo_fraction": 0.1, "batch_size": 4}),
        "offline_updates trains on demonstrations; method 'sac' uses none": ("sac", {"offline_updates": 10}),
        "offline_updates must be an int >= 0": ("gpayn", {"offline_updates": -1}),
        "n_step must be > 0": ("gpayn", {"n_step": 0}),
        "offline_steps is the former name of offline_updates": ("awac", {"offline_steps": 1, "offline_updates": 2}),
    }
    for message, (method, fields) in cases.items():
        with pytest.raises(PolicyConfigError, match=message) as err:
            methods.make_config(method, **fields)
        assert "\n" not in str(err.value)
    with pytest.raises(PolicyConfigError, match="method.n_step 3 sums consecutive buffer rows and needs num_envs 1"):
        TrainConfig(method={"name": "sac", "n_step": 3}, env="Pendulum-v1", num_envs=2)


def test_defaults_change_nothing_and_awac_keeps_its_offline_phase() -> None:
    for name in methods.available():
        cfg = methods.make_config(name)
        assert (cfg.demo_fraction, cfg.n_step) == (None, 3 if name == "ibrl" else 1) and cfg.demo_rows == 0  # IBRL's
        assert cfg.offline_updates == (25_000 if name == "awac" else 0)
        assert {"demo_fraction", "n_step", "offline_updates"} <= cfg.to_dict().keys()
    assert methods.make_config("awac", offline_steps=7).offline_updates == 7  # the former key still reads


# --- n-step returns ------------------------------------------------------------------------------------------------
def _row(state: float, reward: float, next_state: float, terminated: bool = False, truncated: bool = False) -> tuple:
    return [state, 0.0], [0.0], reward, [next_state, 0.0], terminated, truncated


def _hand_built_buffer() -> ReplayBuffer:
    """Rows 0-3 kept demos, 4-9 the online ring, written past its end so that rows 4-5 hold the newest rows and the
    write position is row 6 (the oldest). Wherever a cut is tested, the next row's obs *does* continue the state,
    so only the rule under test stops the sum."""
    buffer = ReplayBuffer(10, 2, 1, keep_demos=True, n_step=3, gamma=0.5)
    demos = [_row(0, 1, 1), _row(1, 2, 2, terminated=True),  # episode A ends in a terminal state
             _row(10, 3, 11), _row(11, 4, 41)]  # episode B runs on past the demos into row 4's obs (41)
    online = [_row(12, 5, 13), _row(13, 6, 14),  # rows 4, 5: overwritten below
              _row(20, 7, 21), _row(21, 8, 22, truncated=True),  # rows 6, 7: a time limit
              _row(22, 9, 23),  # row 8: the loop restarted the episode after it without a flag (row 9 starts at 40)
              _row(40, 10, 41)]  # row 9, then across the ring's end into rows 4 and 5
    newest = [_row(41, 11, 42), _row(42, 12, 20)]  # rows 4, 5; row 5's next obs is row 6's obs, across the write pos
    for rows, is_demo in ((demos, True), (online, False), (newest, False)):
        buffer.add_batch(*(torch.tensor([r[i] for r in rows]) for i in range(6)), is_demo=is_demo)
    assert buffer.pos == 6 and buffer.full and buffer.num_demos() == 4
    return buffer


def test_n_step_sums_stop_at_episode_ends_the_demo_prefix_and_the_write_position() -> None:
    t = _hand_built_buffer().transitions(torch.arange(10))
    # (reward sum, steps k, last next_obs, terminated, truncated), gamma 0.5, n 3, by hand
    expected = {
        0: (1 + 0.5 * 2, 2, 2, True, False),  # stops at the terminal row 1: no bootstrap
        1: (2, 1, 2, True, False),
        2: (3 + 0.5 * 4, 2, 41, False, False),  # the demos never run into the online rows
        3: (4, 1, 41, False, False),
        4: (11 + 0.5 * 12, 2, 20, False, False),  # row 5 is the newest: row 6 is the oldest, not its successor
        5: (12, 1, 20, False, False),
        6: (7 + 0.5 * 8, 2, 22, False, True),  # truncated at row 7: bootstrap from the real state there
        7: (8, 1, 22, False, True),
        8: (9, 1, 23, False, False),  # row 9 does not start where row 8 ended
        9: (10 + 0.5 * 11 + 0.25 * 12, 3, 20, False, False),  # rows 9 -> 4 -> 5 across the ring's end
    }
    want = list(zip(*expected.values(), strict=True))
    torch.testing.assert_close(t.reward, torch.tensor(want[0], dtype=torch.float32), rtol=0, atol=0)
    torch.testing.assert_close(t.discount, 0.5 ** torch.tensor(want[1], dtype=torch.float32), rtol=0, atol=0)
    assert t.next_obs[:, 0].tolist() == list(map(float, want[2]))
    assert t.terminated.tolist() == list(want[3]) and t.truncated.tolist() == list(want[4])
    assert t.obs[:, 0].tolist() == [0, 1, 10, 11, 41, 42, 20, 21, 22, 40]  # each transition starts at its own row


def test_the_td_target_of_an_n_step_row_discounts_by_gamma_to_the_steps_taken() -> None:
    t = _hand_built_buffer().transitions(torch.tensor([0, 6, 9]))
    next_q = torch.tensor([[1.0, 2.0, 4.0], [3.0, 2.5, 8.0]])  # min over critics: 1, 2, 4
    target = critic_target(t.reward, t.terminated, next_q, torch.zeros(3), 0.0, t.discount)
    hand = [2.0 + 0.0,  # terminated after 2 steps: no bootstrap
            11.0 + 0.25 * 2.0,  # truncated after 2 steps: gamma**2 * V(s at the cut)
            18.5 + 0.125 * 4.0]  # 3 steps: gamma**3 * V
    torch.testing.assert_close(target, torch.tensor(hand), rtol=0, atol=0)


@pytest.mark.parametrize("method", ["gpayn", "awac"])
def test_an_update_on_n_step_rows_uses_their_discount(method: str) -> None:
    """Rows that all took 2 steps train exactly as one-step rows would with gamma**2."""
    batch = _episode(16, 3, demo=False, terminated_at=5)
    two_step = dataclasses.replace(batch, discount=torch.full((16,), 0.25))
    agents = {gamma: SACAgent(OBS, ACT, methods.make_config(method, hidden_sizes=(16, 16), gamma=gamma), seed=0)
              for gamma in (0.5, 0.25)}
    n_step = agents[0.5].update(two_step)
    one_step = agents[0.25].update(batch)
    assert n_step["critic_loss"] == one_step["critic_loss"]
    assert agents[0.5].update(batch)["critic_loss"] != agents[0.25].update(batch)["critic_loss"]


def test_n_step_one_samples_exactly_the_stored_rows_as_before() -> None:
    buffer = ReplayBuffer(64, OBS, ACT)
    for i in range(4):
        _add(buffer, _episode(20, i, demo=False))
    batch = buffer.sample(32, torch.Generator().manual_seed(7))
    idx = torch.randint(0, 64, (32,), generator=torch.Generator().manual_seed(7))
    assert batch.discount is None
    for name, stored in (("obs", buffer.obs), ("reward", buffer.reward), ("next_obs", buffer.next_obs),
                         ("terminated", buffer.terminated), ("truncated", buffer.truncated)):
        assert torch.equal(getattr(batch, name), stored[idx]), name


def test_n_step_batches_cross_to_the_learner_process_and_mix_with_demo_batches(tmp_path: Path) -> None:
    run = _run("oerld", tmp_path, n_step=3, demo_batch=4)
    run.place_demos(_episode(30, 0, demo=True), {})
    _add(run.buffer, _episode(30, 1, demo=False))
    batch, demo = run.sample()
    assert batch.discount is not None and demo.discount is not None
    (back, back_demo), = _unpack(_pack([(batch, demo)]))
    for f in dataclasses.fields(Batch):
        assert torch.equal(getattr(back, f.name), getattr(batch, f.name))
    assert torch.equal(back_demo.discount, demo.discount)
    metrics = run.agent.update(back, back_demo)
    assert torch.isfinite(torch.tensor(metrics["critic_loss"]))


def test_n_step_returns_span_real_demo_episodes(demos: Path) -> None:
    """The dataset's transitions chain exactly (next_obs = the next frame's obs), so n-step sums run until the end
    of each episode rather than stopping after one step."""
    from gpayn_policies.dataset_buffer import load_transitions

    rows = load_transitions(demos, mode="state")
    buffer = ReplayBuffer(len(rows), rows.obs.shape[1], rows.action.shape[1], n_step=4, gamma=0.99)
    buffer.extend(rows)
    steps = (buffer.transitions(torch.arange(len(rows))).discount.log() / torch.tensor(0.99).log()).round().long()
    ends = int((rows.terminated | rows.truncated).sum())
    assert torch.bincount(steps, minlength=5).tolist() == [0, ends, ends, ends, len(rows) - 3 * ends]


# --- offline updates -----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["gpayn", "oerld"])
def test_offline_updates_train_on_the_demos_before_the_first_step_and_zero_trains_nothing(
        method: str, tmp_path: Path) -> None:
    for n in (0, 3):
        run = _run(method, tmp_path / str(n), offline_updates=n)
        run.place_demos(_episode(40, 0, demo=True), {})
        before = _weights(run.agent)
        for _ in range(run.method.offline_steps):  # what the training loop runs before its first env step
            run.update(offline=True)
        changed = [not torch.equal(a, b) for a, b in zip(before, _weights(run.agent), strict=True)]
        assert run.agent.num_updates == n and len(run.buffer) == (40 if method == "gpayn" else 0)
        assert all(changed) if n else not any(changed)
        if n:
            assert run.method.describe().startswith("3 offline gradient steps on the demos, then")


def test_every_lever_runs_through_the_training_cli_and_is_recorded(demos: Path, tmp_path: Path) -> None:
    from gpayn_policies.train import main as train_main

    config = tmp_path / "levers.yaml"
    config.write_text("sac: {demo_replacement: keep_demos, demo_fraction: 0.25, n_step: 3, offline_updates: 4}\n")
    out = tmp_path / "run"
    assert train_main(["--method", "gpayn", "--dataset", "local/sugar", "--dataset-root", str(demos), "--steps", "40",
                       "--eval-every", "40", "--output", str(out), "--train-freq", "5", "--config", str(config),
                       *TINY]) == 0
    row = json.loads((out / "metrics.jsonl").read_text().splitlines()[-1])
    assert row["updates"] == 4 + 8  # the offline updates, then one every 5 steps from step 0 (the demos fill a batch)
    last = (out / "checkpoints" / "last").resolve()
    sac = json.loads((last / "config.json").read_text())["sac"]
    assert (sac["demo_fraction"], sac["n_step"], sac["offline_updates"]) == (0.25, 3, 4)
    assert "8 of 32 rows per batch from the kept demos; 3-step returns" in (last / "README.md").read_text()
