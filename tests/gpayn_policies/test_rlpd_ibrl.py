"""RLPD and IBRL as specifications: the random-subset TD target, the ensemble's persistence, IBRL's Q-chosen proposals
and its BC pretraining, and both methods end to end through the training CLI. Real agents, no mocks."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pytest
import torch
import torch.nn.functional as F
from safetensors.torch import load_file
from torch.nn.utils import parameters_to_vector

from gpayn_policies import methods
from gpayn_policies.agent import SACAgent
from gpayn_policies.buffer import Batch
from gpayn_policies.checkpoint import from_pretrained, load_training_state, save_pretrained, stored_modules
from gpayn_policies.learner import ProcessLearner, ThreadLearner
from gpayn_policies.methods.ibrl import ProposalPolicy, bc_loss

from .conftest import ACTION_DIM, OBS_DIM, TINY, make_batch

os.environ.setdefault("HF_HUB_OFFLINE", "1")


def _agent(method: str, seed: int = 0, **fields: object) -> SACAgent:
    base = {"hidden_sizes": (16, 16), "batch_size": 8}
    if method == "ibrl":
        base |= {"bc_hidden_sizes": (16, 16), "n_step": 1}
    return SACAgent(OBS_DIM, ACTION_DIM, methods.make_config(method, **(base | fields)), seed=seed)


def _update(agent: SACAgent, i: int) -> dict:
    return dict(agent.update(make_batch(4, seed=i), make_batch(4, seed=1000 + i)))


def _twin_generator(agent: SACAgent) -> torch.Generator:
    """A generator in the agent's generator's current state: it draws what the agent's next draws will be."""
    return torch.Generator().set_state(agent.generator.get_state())


# --- RLPD: the ensemble target ---------------------------------------------------------------------------------------
def test_the_td_target_takes_the_minimum_over_the_drawn_subset_of_the_target_critics() -> None:
    agent = _agent("rlpd", hidden_sizes=(3,), n_critics=4, target_subset=2)
    critic = agent.critic_target
    with torch.no_grad():
        critic.norm_scales[0].uniform_(0.5, 1.5, generator=torch.Generator().manual_seed(1))
    batch = make_batch(8, seed=3)
    twin = _twin_generator(agent)
    members = torch.randperm(4, generator=twin)[:2]  # drawn first, then the next action
    next_action = agent.actor.sample(batch.next_obs, twin).action
    with torch.no_grad():
        target, _ = agent.method.td_target(agent, batch)
        q = []  # every member by hand: Linear -> LayerNorm (affine) -> ReLU -> Linear
        for i in range(4):
            h = batch.next_obs @ critic.in_obs[i] + next_action @ critic.in_action[i] + critic.in_bias[i, 0]
            h = F.relu(F.layer_norm(h, (3,), critic.norm_scales[0][i, 0], critic.norm_shifts[0][i, 0]))
            q.append(h @ critic.weights[0][i, :, 0] + critic.biases[0][i, 0, 0])
        q = torch.stack(q)
    bootstrap = 0.99 * (~batch.terminated).float()
    torch.testing.assert_close(target, batch.reward + bootstrap * q[members].min(dim=0).values)
    all_four = batch.reward + bootstrap * q.min(dim=0).values
    assert len(set(members.tolist())) == 2 and not torch.allclose(target, all_four)  # the subset is what counts


def test_every_gradient_step_draws_a_fresh_subset_and_equal_seeds_draw_equal_ones() -> None:
    a, b = _agent("rlpd", n_critics=10, target_subset=2), _agent("rlpd", n_critics=10, target_subset=2)
    drawn = []
    for i in range(30):
        drawn.append(tuple(torch.randperm(10, generator=_twin_generator(a))[:2].tolist()))  # what update i draws
        assert _update(a, i) == _update(b, i)
    assert len(set(drawn)) > 10 and all(len(set(pair)) == 2 for pair in drawn)
    assert torch.equal(parameters_to_vector(a.critic.parameters()), parameters_to_vector(b.critic.parameters()))


def test_the_actor_steps_once_per_interval_and_maximises_the_ensemble_mean() -> None:
    agent = _agent("rlpd", actor_update_interval=3)
    actor_before = parameters_to_vector(agent.actor.parameters()).clone()
    steps = [_update(agent, i) for i in range(6)]
    assert ["actor_loss" in m for m in steps] == [False, False, True, False, False, True]
    assert not torch.equal(actor_before, parameters_to_vector(agent.actor.parameters()))
    # the RLPD actor objective: alpha log pi - mean_i Q_i; IBRL's: the minimum
    from gpayn_policies.methods.sac import actor_loss

    q_pi, log_prob = torch.tensor([[1.0, 4.0], [3.0, 0.0]]), torch.tensor([0.5, -0.5])
    assert actor_loss(log_prob, q_pi.mean(dim=0, keepdim=True), 0.1).item() == pytest.approx(
        ((0.05 - 2.0) + (-0.05 - 2.0)) / 2)


# --- persistence: checkpoints and the learner process --------------------------------------------------------------
@pytest.mark.parametrize("method", ["rlpd", "ibrl"])
def test_the_ensemble_and_the_bc_actor_round_trip_through_a_checkpoint(method: str, tmp_path: Path) -> None:
    agent = _agent(method)
    if method == "ibrl":
        for i in range(3):
            agent.pretrain(make_batch(8, seed=50 + i))
    for i in range(5):
        _update(agent, i)
    save_pretrained(agent, tmp_path / "ckpt", obs_mode="state", obs_names=[f"o{i}" for i in range(OBS_DIM)],
                    training_state=True)
    tensors = load_file(tmp_path / "ckpt" / "model.safetensors")
    assert tensors["critic.in_obs"].shape[0] == tensors["critic_target.in_obs"].shape[0] == agent.cfg.n_critics
    assert any(k.startswith("bc_actor.") for k in tensors) == (method == "ibrl")
    loaded, _ = from_pretrained(tmp_path / "ckpt")
    load_training_state(loaded, tmp_path / "ckpt")
    for (name, module), (_, back) in zip(stored_modules(agent), stored_modules(loaded), strict=True):
        for (key, x), (_, y) in zip(module.state_dict().items(), back.state_dict().items(), strict=True):
            assert torch.equal(x, y), name + key
    obs = torch.randn(5, OBS_DIM)
    torch.testing.assert_close(loaded.act(obs, deterministic=True, actor=loaded.policy_actor),
                               agent.act(obs, deterministic=True, actor=agent.policy_actor), rtol=0, atol=0)
    assert _update(loaded, 9) == _update(agent, 9)  # the resumed agent takes the same next step


@pytest.mark.parametrize("method", ["rlpd", "ibrl"])
def test_the_learner_process_carries_the_ensemble_and_the_acting_policy(method: str) -> None:
    runs = []
    for kind in (ThreadLearner, ProcessLearner):
        agent = _agent(method, n_critics=4, actor_update_interval=2)
        if method == "ibrl":
            agent.pretrain(make_batch(8, seed=7))
        learner = kind()
        learner.attach(agent)
        try:
            acted = []
            for i in range(4):
                learner.submit([(make_batch(4, seed=i), make_batch(4, seed=100 + i)) for _ in range(2)])
                acted.append(parameters_to_vector(learner.acting_actor.parameters()).clone())
            learner.sync(full=True)
        finally:
            learner.close()
        runs.append((agent, torch.stack(acted)))
    (a, acted_a), (b, acted_b) = runs
    assert torch.equal(acted_a, acted_b) and not torch.equal(acted_b[0], acted_b[-1])
    assert isinstance(a.acting_policy, ProposalPolicy) == (method == "ibrl")
    for (name, x), (_, y) in zip(a.state_dict().items(), b.state_dict().items(), strict=True):
        if isinstance(x, dict) and name.endswith("optimizer"):
            continue
        for key in x if isinstance(x, dict) else [None]:
            assert torch.equal(torch.as_tensor(x if key is None else x[key]),
                               torch.as_tensor(y if key is None else y[key])), (name, key)


# --- IBRL: proposals chosen by Q ------------------------------------------------------------------------------------
def _ibrl_case(q_rl_action: float, bc_action: float, **fields: object) -> SACAgent:
    """An IBRL agent whose critics all score Q(s, a) = relu(a_0), whose RL actor's mean action is ``q_rl_action``
    (with sigma ~ 0) and whose BC actor always proposes ``bc_action``, in every dimension."""
    agent = _agent("ibrl", hidden_sizes=(1,), critic_layer_norm=False, n_critics=2, **fields)
    with torch.no_grad():
        for critic in (agent.critic, agent.critic_target):
            for p in critic.parameters():
                p.zero_()
            critic.in_action[:, 0, 0] = 1.0
            critic.weights[-1].fill_(1.0)
        head = agent.actor.head
        head.weight.zero_()
        head.bias.copy_(torch.tensor([math.atanh(q_rl_action)] * ACTION_DIM + [-20.0] * ACTION_DIM))
        out = agent.bc_actor.trunk[-1]
        out.weight.zero_()
        out.bias.fill_(math.atanh(bc_action))
    return agent


def test_ibrl_takes_the_bc_proposal_where_its_q_is_higher_and_the_rl_one_elsewhere() -> None:
    obs = torch.randn(6, OBS_DIM)
    for q_rl_action, bc_action, winner in ((-0.5, 0.8, 0.8), (0.5, -0.8, 0.5), (0.3, 0.6, 0.6)):
        for selection in ("greedy", "soft"):
            agent = _ibrl_case(q_rl_action, bc_action, act_selection=selection)
            evaluation = agent.act(obs, deterministic=True, actor=agent.policy_actor)  # what evaluation takes
            torch.testing.assert_close(evaluation, torch.full((6, ACTION_DIM), winner))
        greedy = _ibrl_case(q_rl_action, bc_action, act_selection="greedy").act(obs)  # acting, greedy
        torch.testing.assert_close(greedy, torch.full((6, ACTION_DIM), winner), atol=1e-5, rtol=0)


def test_ibrl_soft_acting_takes_the_bc_proposal_with_its_softmax_probability() -> None:
    agent = _ibrl_case(0.2, 0.6, act_selection="soft", selection_beta=2.0)  # Q: 0.2 vs 0.6
    actions = agent.act(torch.randn(4000, OBS_DIM))
    took_bc = (actions[:, 0] - 0.6).abs() < 1e-4
    assert bool((((actions[:, 0] - 0.2).abs() < 1e-4) | took_bc).all())
    assert took_bc.float().mean().item() == pytest.approx(torch.sigmoid(torch.tensor(2.0 * 0.4)).item(), abs=0.03)


def test_ibrl_bootstraps_from_the_proposal_with_the_higher_q() -> None:
    batch = make_batch(8, seed=2)
    for q_rl_action, bc_action, value, rate in ((-0.5, 0.8, 0.8, 1.0), (0.5, -0.8, 0.5, 0.0)):
        agent = _ibrl_case(q_rl_action, bc_action)
        with torch.no_grad():
            target, metrics = agent.method.td_target(agent, batch)
        expected = batch.reward + 0.99 * (~batch.terminated).float() * value
        torch.testing.assert_close(target, expected, atol=1e-5, rtol=0)
        assert metrics["bc_target_rate"].item() == rate


def test_bc_pretraining_lowers_the_bc_loss_and_online_updates_leave_the_bc_actor_alone() -> None:
    agent = _agent("ibrl", bc_lr=1e-3, bc_dropout=0.1)
    demo = make_batch(64, seed=5)
    demo = Batch(demo.obs, torch.tanh(demo.obs[:, :ACTION_DIM]), demo.reward, demo.next_obs, demo.terminated,
                 demo.truncated, torch.ones(64, dtype=torch.bool))
    rl_before = parameters_to_vector(agent.actor.parameters()).clone()
    with torch.no_grad():
        before = bc_loss(agent.bc_actor(demo.obs), demo.action).item()
    losses = [agent.pretrain(demo)["bc_loss"] for _ in range(300)]
    with torch.no_grad():
        after = bc_loss(agent.bc_actor(demo.obs), demo.action).item()
    assert after < 0.25 * before and losses[-1] < losses[0]
    assert torch.equal(rl_before, parameters_to_vector(agent.actor.parameters())) and agent.num_updates == 0
    bc = parameters_to_vector(agent.bc_actor.parameters()).clone()
    for i in range(5):
        _update(agent, i)
    assert torch.equal(bc, parameters_to_vector(agent.bc_actor.parameters()))  # frozen after pretraining


def test_ibrl_refuses_an_entropy_backup_and_states_its_published_values() -> None:
    cfg = methods.make_config("ibrl")
    assert (cfg.n_critics, cfg.target_subset, cfg.actor_q, cfg.act_selection, cfg.selection_beta) == (
        5, 2, "min", "soft", 10.0)
    assert (cfg.train_freq, cfg.gradient_steps, cfg.actor_update_interval, cfg.bc_updates) == (2, 5, 5, 100_000)
    assert (cfg.actor_lr, cfg.tau, cfg.n_step, cfg.bc_hidden_sizes, cfg.bc_dropout) == (
        1e-4, 0.01, 3, (1024, 1024, 1024), 0.5)
    assert methods.make_config("ibrl", bc_hidden_sizes=[8, 8]).bc_hidden_sizes == (8, 8)
    with pytest.raises(methods.PolicyConfigError, match="backup_entropy must be false"):
        methods.make_config("ibrl", backup_entropy=True)
    with pytest.raises(methods.PolicyConfigError, match="act_selection must be one of"):
        methods.make_config("ibrl", act_selection="eps")


# --- end to end ----------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("method", "sac", "updates"), [
    ("rlpd", "{n_critics: 4, gradient_steps: 2, actor_update_interval: 2}", 16 * 2),
    ("ibrl", "{bc_updates: 30, bc_hidden_sizes: [32, 32]}", 8 * 5),
])
def test_rlpd_and_ibrl_train_through_the_cli(method: str, sac: str, updates: int, demos: Path,
                                             tmp_path: Path) -> None:
    from gpayn_policies.train import main as train_main

    config = tmp_path / "cfg.yaml"
    config.write_text(f"sac: {sac}\n")
    out = tmp_path / "run"
    assert train_main(["--method", method, "--dataset", "local/sugar", "--dataset-root", str(demos), "--steps", "48",
                       "--eval-every", "48", "--output", str(out), "--config", str(config), *TINY]) == 0
    row = json.loads((out / "metrics.jsonl").read_text().splitlines()[-1])
    # updates start once the agent buffer holds a batch (32 online rows): rounds due at steps 32..47
    assert row["updates"] == updates and math.isfinite(row["critic_loss"]) and "actor_loss" in row
    last = (out / "checkpoints" / "last").resolve()
    tensors = load_file(last / "model.safetensors")
    n_critics = 4 if method == "rlpd" else 5
    assert tensors["critic.in_obs"].shape[0] == n_critics
    assert any(k.startswith("bc_actor.") for k in tensors) == (method == "ibrl")
    card = (last / "README.md").read_text()
    assert f"{n_critics} LayerNorm critics, TD target min over a random 2" in card
    if method == "ibrl":
        assert "30 BC updates of the proposal actor" in card and "bc_target_rate" in row
