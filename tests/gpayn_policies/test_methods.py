"""The method registry: each method says where demos go, its schedule and its defaults; adding one is one class."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import pytest
import torch

from gpayn_policies import methods
from gpayn_policies.agent import SACAgent
from gpayn_policies.errors import PolicyConfigError
from gpayn_policies.methods.sac import SAC

from .conftest import ACTION_DIM, OBS_DIM, make_batch


def test_registry_lists_the_four_compared_methods() -> None:
    assert set(methods.available()) >= {"sac", "gpayn", "oerld", "awac"}
    with pytest.raises(PolicyConfigError, match="unknown method 'td3'; valid choices: sac, gpayn, oerld, awac"):
        methods.get("td3")


def test_each_method_states_its_demos_schedule_and_paper_defaults() -> None:
    m = {name: methods.for_config(methods.make_config(name)) for name in ("sac", "gpayn", "oerld", "awac")}
    assert {k: v.demos for k, v in m.items()} == {"sac": "none", "gpayn": "agent_buffer",
                                                  "oerld": "separate_buffer", "awac": "agent_buffer"}
    assert m["sac"].schedule == m["gpayn"].schedule == m["oerld"].schedule == (10, 1)
    assert m["awac"].schedule == (1, 1) and m["awac"].offline_steps == 25_000
    assert m["awac"].actor_weight_decay == 1e-4 and m["awac"].cfg.lam == 0.3
    assert m["oerld"].demo_batch_size == 32 and m["oerld"].cfg.bc_weight == pytest.approx(1 / 3e-4)
    assert not m["gpayn"].keep_demos
    assert methods.for_config(methods.make_config("gpayn", demo_replacement="keep_demos")).keep_demos
    assert m["awac"].describe() == "25000 offline gradient steps on the demos, then 1 gradient step every 1 env step"
    assert m["gpayn"].describe() == "1 gradient step every 10 env steps"


def test_rlpd_splits_each_batch_between_demos_and_online_rows() -> None:
    m = methods.for_config(methods.make_config("rlpd"))
    assert m.demos == "separate_buffer" and m.schedule == (1, 20) and m.cfg.actor_update_interval == 20
    assert (m.demo_batch_size, m.online_batch_size) == (128, 128)
    assert m.cfg.critic_layer_norm and not m.cfg.backup_entropy and m.cfg.target_entropy == -7.5
    assert (m.cfg.n_critics, m.cfg.target_subset, m.cfg.actor_q) == (10, 2, "mean")
    agent = SACAgent(OBS_DIM, ACTION_DIM, methods.make_config("rlpd", hidden_sizes=(16, 16), batch_size=8))
    assert agent.critic.layer_norm and agent.critic.n_critics == 10
    metrics = agent.update(make_batch(4), make_batch(4, seed=1))
    assert torch.isfinite(torch.stack(list(metrics.tensors().values()))).all()
    with pytest.raises(PolicyConfigError, match="demo_ratio"):
        methods.make_config("rlpd", demo_ratio=1.0)
    with pytest.raises(PolicyConfigError, match="target_subset 11 must be at most n_critics 10"):
        methods.make_config("rlpd", target_subset=11)


def test_without_entropy_backup_the_target_is_reward_plus_discounted_min_q() -> None:
    from gpayn_policies.methods.sac import critic_target

    next_q = torch.tensor([[1.0, 2.0], [3.0, 0.5]])
    target = critic_target(torch.tensor([0.5, 1.0]), torch.tensor([False, True]), next_q,
                           torch.tensor([-3.0, -3.0]), 0.0, 0.9)
    torch.testing.assert_close(target, torch.tensor([0.5 + 0.9 * 1.0, 1.0]))


def test_make_config_refuses_another_methods_fields() -> None:
    with pytest.raises(PolicyConfigError, match=r"unknown gpayn config keys \['lam'\]"):
        methods.make_config("gpayn", lam=1.0)
    with pytest.raises(PolicyConfigError, match="demo_replacement must be one of"):
        methods.make_config("gpayn", demo_replacement="lifo")
    with pytest.raises(PolicyConfigError, match="bc_weight must be a finite number >= 0"):
        methods.make_config("oerld", bc_weight=-1.0)


def test_config_round_trips_through_its_dict() -> None:
    cfg = methods.make_config("awac", hidden_sizes=(8, 8), lam=0.5)
    d = cfg.to_dict()
    assert d["method"] == "awac" and d["hidden_sizes"] == [8, 8]
    assert methods.make_config(d.pop("method"), **d) == cfg


def test_a_new_method_is_one_registered_class() -> None:
    """E.g. SAC with a fixed temperature: a config subclass, a Method subclass, @register; nothing else changes."""
    from gpayn_policies.config import SACConfig

    @dataclass
    class FixedAlphaConfig(SACConfig):
        method: ClassVar[str] = "test_fixed_alpha"
        learn_alpha: bool = False

    @methods.register
    class FixedAlpha(SAC):
        name = "test_fixed_alpha"
        config_class = FixedAlphaConfig

    assert "test_fixed_alpha" in methods.available()
    cfg = methods.make_config("test_fixed_alpha", hidden_sizes=(16, 16), batch_size=8, buffer_size=100)
    agent = SACAgent(OBS_DIM, ACTION_DIM, cfg, seed=0)
    before = agent.log_alpha.item()
    metrics = agent.update(make_batch(8))
    assert agent.log_alpha.item() == before and "alpha_loss" not in metrics
    assert isinstance(agent.method, FixedAlpha) and torch.isfinite(torch.tensor(metrics["critic_loss"]))
