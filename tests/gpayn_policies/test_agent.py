"""SACAgent.update for every method: it learns something, stays finite, and fails loudly."""

from __future__ import annotations

import copy
import dataclasses

import pytest
import torch

from gpayn_policies.agent import SACAgent
from gpayn_policies.config import SACConfig
from gpayn_policies.errors import NonFiniteLossError, PolicyConfigError
from gpayn_policies.methods import make_config

from .conftest import ACTION_DIM, OBS_DIM, make_batch


def _agent(cfg: SACConfig, method: str = "sac", **overrides) -> SACAgent:
    return SACAgent(OBS_DIM, ACTION_DIM, make_config(method, **{**dataclasses.asdict(cfg), **overrides}), seed=0)


def _snapshot(module: torch.nn.Module) -> list[torch.Tensor]:
    return [p.detach().clone() for p in module.parameters()]


@pytest.mark.parametrize("method", ["sac", "gpayn", "oerld", "awac"])
def test_update_changes_every_trained_parameter_and_stays_finite(tiny_cfg: SACConfig, method: str) -> None:
    agent = _agent(tiny_cfg, method)
    actor, critic, target = _snapshot(agent.actor), _snapshot(agent.critic), _snapshot(agent.critic_target)
    log_alpha = agent.log_alpha.item()
    demo = make_batch(4, seed=9) if method == "oerld" else None
    for i in range(3):
        metrics = agent.update(make_batch(16, seed=i), demo)
    assert agent.num_updates == 3
    assert all(not torch.equal(a, b) for a, b in zip(actor, agent.actor.parameters(), strict=True))
    assert all(not torch.equal(a, b) for a, b in zip(critic, agent.critic.parameters(), strict=True))
    assert all(not torch.equal(a, b) for a, b in zip(target, agent.critic_target.parameters(), strict=True))
    assert (agent.log_alpha.item() != log_alpha) == (method != "awac")
    values = dict(metrics)
    assert values and all(torch.isfinite(torch.tensor(v)) for v in values.values())
    if method == "oerld":
        assert {"bc_loss", "q_filter_rate", "sac_actor_loss"} <= values.keys()


def test_target_critic_moves_by_tau_towards_the_online_critic(tiny_cfg: SACConfig) -> None:
    agent = _agent(tiny_cfg, tau=0.25)
    before = _snapshot(agent.critic_target)
    agent.update(make_batch(16))
    for old, new, online in zip(before, agent.critic_target.parameters(), agent.critic.parameters(), strict=True):
        torch.testing.assert_close(new, 0.75 * old + 0.25 * online)


def test_averaged_actor_follows_the_online_actor_and_is_what_evaluation_and_checkpoints_use(
        tiny_cfg: SACConfig, tmp_path) -> None:
    from gpayn_policies.checkpoint import from_pretrained, save_pretrained

    plain = _agent(tiny_cfg)
    assert plain.actor_ema is None and plain.policy_actor is plain.actor and "actor_ema" not in plain.state_dict()
    agent = _agent(tiny_cfg, actor_ema_tau=0.25)
    before = _snapshot(agent.actor_ema)
    agent.update(make_batch(16))
    for old, new, online in zip(before, agent.actor_ema.parameters(), agent.actor.parameters(), strict=True):
        torch.testing.assert_close(new, 0.75 * old + 0.25 * online)
    assert agent.policy_actor is agent.actor_ema
    obs = make_batch(8, seed=3).obs
    online = agent.act(obs, deterministic=True)
    averaged = agent.act(obs, deterministic=True, actor=agent.policy_actor)
    assert not torch.equal(online, averaged)
    loaded, _ = from_pretrained(save_pretrained(agent, tmp_path / "ckpt", obs_mode="state",
                                                obs_names=["s"] * OBS_DIM))
    torch.testing.assert_close(loaded.act(obs, deterministic=True, actor=loaded.policy_actor), averaged)
    resumed = _agent(tiny_cfg, actor_ema_tau=0.25)
    resumed.load_state_dict(copy.deepcopy(agent.state_dict()))
    agent.update(make_batch(16, seed=1))
    resumed.update(make_batch(16, seed=1))
    for a, b in zip(agent.actor_ema.parameters(), resumed.actor_ema.parameters(), strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    with pytest.raises(PolicyConfigError, match="actor_ema_tau"):
        make_config("gpayn", actor_ema_tau=1.5)


def test_polyak_with_tau_one_copies_the_weights(tiny_cfg: SACConfig) -> None:
    agent = _agent(tiny_cfg)
    with torch.no_grad():
        for p in agent.critic.parameters():
            p.add_(1.0)
    agent.polyak_update(1.0)
    for a, b in zip(agent.critic.parameters(), agent.critic_target.parameters(), strict=True):
        torch.testing.assert_close(a, b)


def test_truncated_flag_does_not_change_the_update_but_terminated_does(tiny_cfg: SACConfig) -> None:
    batch = make_batch(16)
    variants = {
        "base": batch,
        "truncated": dataclasses.replace(batch, truncated=~batch.truncated),
        "terminated": dataclasses.replace(batch, terminated=~batch.terminated),
    }
    losses = {name: _agent(tiny_cfg).update(b)["critic_loss"] for name, b in variants.items()}
    assert losses["truncated"] == losses["base"]
    assert losses["terminated"] != losses["base"]


def test_same_seed_gives_identical_updates(tiny_cfg: SACConfig) -> None:
    a, b = _agent(tiny_cfg), _agent(tiny_cfg)
    for i in range(2):
        ma, mb = a.update(make_batch(16, seed=i)), b.update(make_batch(16, seed=i))
    assert dict(ma) == dict(mb)


def test_non_finite_loss_raises_with_the_loss_names(tiny_cfg: SACConfig) -> None:
    batch = make_batch(16)
    batch.reward[3] = float("nan")
    with pytest.raises(NonFiniteLossError, match=r"non-finite loss at update 1: .*critic_loss=nan"):
        _agent(tiny_cfg).update(batch)


def test_oerld_needs_a_demo_batch_and_other_methods_refuse_one(tiny_cfg: SACConfig) -> None:
    with pytest.raises(PolicyConfigError, match="'oerld' needs a demo_batch of 32 rows"):
        _agent(tiny_cfg, "oerld").update(make_batch(16))
    with pytest.raises(PolicyConfigError, match="'gpayn' takes no demo_batch"):
        _agent(tiny_cfg, "gpayn").update(make_batch(16), make_batch(4))
    with pytest.raises(PolicyConfigError, match="'awac' takes no demo_batch"):
        _agent(tiny_cfg, "awac").update(make_batch(16), make_batch(4))


def test_oerld_bc_pulls_the_policy_towards_demo_actions(tiny_cfg: SACConfig) -> None:
    demo = make_batch(32, seed=5)
    demo = dataclasses.replace(demo, action=torch.full_like(demo.action, 0.8))
    agent = _agent(tiny_cfg, "oerld", bc_weight=100.0, actor_lr=1e-3)
    start = agent.act(demo.obs, deterministic=True)
    for i in range(30):
        agent.update(make_batch(16, seed=i), demo)
    end = agent.act(demo.obs, deterministic=True)
    assert (end - 0.8).abs().mean() < (start - 0.8).abs().mean()


def test_awac_raises_the_likelihood_of_buffer_actions(tiny_cfg: SACConfig) -> None:
    agent = _agent(tiny_cfg, "awac", actor_lr=1e-3)
    batch = make_batch(16)
    start = agent.actor.log_prob(batch.obs, batch.action).mean().item()
    for _ in range(20):
        agent.update(batch)
    assert agent.actor.log_prob(batch.obs, batch.action).mean().item() > start


def test_act_returns_bounded_actions_for_single_and_batched_obs(tiny_cfg: SACConfig) -> None:
    agent = _agent(tiny_cfg)
    single = agent.act(torch.randn(OBS_DIM))
    batched = agent.act(torch.randn(5, OBS_DIM), deterministic=True)
    assert single.shape == (ACTION_DIM,) and batched.shape == (5, ACTION_DIM)
    assert single.abs().max() <= 1 and batched.abs().max() <= 1


def test_state_dict_round_trip_continues_identically(tiny_cfg: SACConfig) -> None:
    a = _agent(tiny_cfg)
    a.update(make_batch(16, seed=0))
    b = SACAgent(OBS_DIM, ACTION_DIM, tiny_cfg, seed=123)
    b.load_state_dict(copy.deepcopy(a.state_dict()))  # like save -> load: no tensors shared with `a`
    assert dict(a.update(make_batch(16, seed=1))) == dict(b.update(make_batch(16, seed=1)))


@pytest.mark.parametrize("method", ["sac", "oerld", "awac"])
def test_pre_update_critic_order_matches_a_manual_simultaneous_step(tiny_cfg: SACConfig, method: str) -> None:
    """actor_uses_updated_critic=False: the actor gradient comes from the critic as it was before the update."""
    demo = make_batch(4, seed=9) if method == "oerld" else None
    joint = _agent(tiny_cfg, method, actor_uses_updated_critic=False)
    frozen = _agent(tiny_cfg, method, actor_uses_updated_critic=True, critic_lr=1e-30)  # critic ~ does not move
    joint.update(make_batch(16), demo)
    frozen.update(make_batch(16), demo)
    for a, b in zip(joint.actor.parameters(), frozen.actor.parameters(), strict=True):
        torch.testing.assert_close(a, b)
    assert not torch.equal(joint.critic.in_obs, frozen.critic.in_obs)


def test_metrics_read_as_floats_and_keep_their_tensors(tiny_cfg: SACConfig) -> None:
    metrics = _agent(tiny_cfg).update(make_batch(16))
    assert {"critic_loss", "actor_loss", "alpha_loss", "alpha", "entropy", "q_mean"} <= set(metrics)
    assert isinstance(metrics["critic_loss"], float)
    assert metrics.tensors()["critic_loss"].item() == pytest.approx(metrics["critic_loss"])


def test_awac_actor_loss_sums_over_the_batch_like_d3rlpy(tiny_cfg: SACConfig) -> None:
    """Doubling the batch (same rows twice) doubles d3rlpy's summed loss; a mean would keep it."""
    batch = make_batch(16)
    twice = batch.cat(batch)
    small = _agent(tiny_cfg, "awac").update(batch)["actor_loss"]
    big = _agent(tiny_cfg, "awac").update(twice)["actor_loss"]
    assert big == pytest.approx(2 * small, rel=0.2)  # the policy sample inside the advantage differs slightly


def test_saturated_demo_actions_have_a_bounded_log_prob(tiny_cfg: SACConfig) -> None:
    agent = _agent(tiny_cfg, "awac")
    obs = torch.randn(4, OBS_DIM)
    at_one = agent.actor.log_prob(obs, torch.ones(4, ACTION_DIM))
    near_one = agent.actor.log_prob(obs, torch.full((4, ACTION_DIM), 0.999))
    torch.testing.assert_close(at_one, near_one)  # clipped to 1 - 1e-3 before atanh
    assert torch.isfinite(at_one).all() and (at_one > -60 * ACTION_DIM).all()


def test_act_samples_like_the_actor_with_the_same_noise(tiny_cfg: SACConfig) -> None:
    a, b = _agent(tiny_cfg), _agent(tiny_cfg)
    obs = torch.randn(6, OBS_DIM)
    torch.testing.assert_close(a.act(obs), b.actor.sample(obs, b.generator).action)
    torch.testing.assert_close(a.act(obs, deterministic=True), b.actor.deterministic(obs))
