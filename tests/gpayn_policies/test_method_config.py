"""One registered method config per run (issue 28): its spellings, the former ``sac:`` section, and the method's
own hooks (where the demos go, its update on the run's agent)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest
import torch

from gpayn_policies import methods
from gpayn_policies.agent import SACAgent
from gpayn_policies.errors import PolicyConfigError
from gpayn_policies.methods.oerld import OERLDConfig
from gpayn_policies.run import Run
from gpayn_policies.train_config import TrainConfig

from .conftest import ACTION_DIM, OBS_DIM, make_batch

PENDULUM = {"env": "Pendulum-v1", "dataset_root": "unused", "obs": "state"}


def test_a_name_a_mapping_and_a_config_object_make_the_same_method_config() -> None:
    by_object = TrainConfig(method=methods.make_config("oerld", demo_batch=8), **PENDULUM)
    by_mapping = TrainConfig(method={"name": "oerld", "demo_batch": 8}, **PENDULUM)
    assert isinstance(by_object.method, OERLDConfig) and by_object.method == by_mapping.method
    assert by_mapping.method.name == "oerld" and TrainConfig(method="oerld", **PENDULUM).method.demo_batch == 32


def test_to_dict_writes_the_method_mapping_and_from_dict_reads_it_back() -> None:
    cfg = TrainConfig(method={"name": "ibrl", "bc_hidden_sizes": [8, 8], "n_step": 2}, **PENDULUM)
    data = json.loads(json.dumps(cfg.to_dict()))
    assert data["method"]["name"] == "ibrl" and "sac" not in data
    assert TrainConfig.from_dict(data) == cfg


def test_the_former_sac_section_is_read_as_the_methods_fields() -> None:
    old = {"method": "oerld", "sac": {"demo_batch": 8, "hidden_sizes": [16, 16], "offline_steps": 3}, **PENDULUM}
    cfg = TrainConfig.from_dict(old)
    assert (cfg.method.name, cfg.method.demo_batch, cfg.method.hidden_sizes) == ("oerld", 8, (16, 16))
    assert cfg.method.offline_updates == 3  # and its own former key is renamed too
    assert cfg == TrainConfig.from_dict({"method": {"name": "oerld", "demo_batch": 8, "hidden_sizes": [16, 16],
                                                    "offline_updates": 3}, **PENDULUM})


def test_a_train_config_json_of_the_former_spelling_loads(tmp_path: Path) -> None:
    """What ``train_config.json`` held before issue 28 (``method`` a name, the method's fields under ``sac``)."""
    legacy = TrainConfig(method={"name": "gpayn", "n_step": 3}, **PENDULUM).to_dict()
    fields = legacy.pop("method")
    legacy |= {"method": fields.pop("name"), "sac": fields}
    (tmp_path / "train_config.json").write_text(json.dumps(legacy))
    cfg = TrainConfig.from_dict(json.loads((tmp_path / "train_config.json").read_text()))
    assert cfg.method == methods.make_config("gpayn", n_step=3)


@pytest.mark.parametrize(("data", "message"), [
    ({"method": "sac", "sac": {"demo_batch": 8}}, r"unknown sac config keys \['demo_batch'\]; valid keys: \["),
    ({"method": {"name": "gpayn", "demo_batch": 8}}, r"unknown gpayn config keys \['demo_batch'\]; valid keys: \["),
    ({"method": "td3"}, "unknown method 'td3'; valid choices: sac, gpayn, oerld, awac"),
    ({"method": {"demo_batch": 8}}, "method needs its name.*valid names: sac, gpayn"),
    ({"method": {"name": "oerld", "demo_batch": 8}, "sac": {"demo_batch": 16}},
     r"\['demo_batch'\] given twice with different values"),
    ({"method": "sac", "sac": {"method": "oerld"}}, "the sac section is method 'oerld'.s config but method is 'sac'"),
])
def test_an_unknown_or_mismatched_method_field_is_an_error_naming_the_valid_ones(data: dict, message: str) -> None:
    with pytest.raises(PolicyConfigError, match=message):
        TrainConfig.from_dict({**data, **PENDULUM})


def test_every_methods_demo_placement_does_what_its_label_says(tmp_path: Path) -> None:
    demos = dataclasses.replace(make_batch(12, obs_dim=3, action_dim=1), is_demo=torch.ones(12, dtype=torch.bool))
    for name in methods.available():
        run = Run(TrainConfig(method={"name": name, "hidden_sizes": (8, 8), "batch_size": 8, "buffer_size": 100},
                              output=str(tmp_path / name), **PENDULUM), 3, 1, ["a", "b", "c"])
        label = run.method.demos
        if label == "none":
            with pytest.raises(PolicyConfigError, match="uses no demonstrations"):
                run.place_demos(demos, {})
            continue
        run.place_demos(demos, {})
        assert (len(run.buffer), run.demo_buffer is not None) == (
            (12, False) if label == "agent_buffer" else (0, True)), name
        assert run.method.demos_in_agent_buffer == (label == "agent_buffer")
        if run.demo_buffer is not None:
            assert len(run.demo_buffer) == 12 and run.demo_buffer.num_demos() == 12


def test_the_run_builds_its_method_once_and_its_agent_updates_with_it(tmp_path: Path) -> None:
    run = Run(TrainConfig(method={"name": "sac", "hidden_sizes": (8, 8), "batch_size": 8}, output=str(tmp_path),
                          **PENDULUM), 3, 1, ["a", "b", "c"])
    assert run.agent.method is run.method and run.agent.cfg is run.cfg.method is run.method.cfg
    with pytest.raises(ValueError, match="must be its method's"):
        SACAgent(OBS_DIM, ACTION_DIM, methods.make_config("sac"), method=run.method)


def test_restore_loads_the_checkpoint_into_the_runs_own_agent(tmp_path: Path) -> None:
    cfg = TrainConfig(method={"name": "sac", "hidden_sizes": (8, 8), "batch_size": 8}, output=str(tmp_path),
                      **PENDULUM)
    run = Run(cfg, OBS_DIM, ACTION_DIM, [f"o{i}" for i in range(OBS_DIM)])
    run.out.mkdir(parents=True, exist_ok=True)
    for _ in range(3):
        run.agent.update(make_batch(8))
    run.save(None)
    saved = {k: v.clone() for k, v in run.agent.actor.state_dict().items()}
    other = Run(cfg, OBS_DIM, ACTION_DIM, [f"o{i}" for i in range(OBS_DIM)])
    agent = other.agent
    assert other.restore() and other.agent is agent and agent.num_updates == 3
    assert all(torch.equal(v, agent.actor.state_dict()[k]) for k, v in saved.items())
    assert torch.equal(agent.log_alpha, run.agent.log_alpha)
