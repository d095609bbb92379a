"""Every shipped experiment config gives a valid training config for every method and budget."""

from __future__ import annotations

from pathlib import Path

import pytest

from gpayn_policies.errors import GpaynError
from gpayn_policies.experiment import CONFIG_DIR, load_experiment, parse_variant, train_config
from gpayn_policies.train_config import TrainConfig

PAIRS = sorted(p.stem for p in CONFIG_DIR.glob("*.yaml"))


@pytest.mark.parametrize("pair", PAIRS)
@pytest.mark.parametrize("budget", ["cpu", "paper"])
def test_experiment_configs_build_every_method(pair: str, budget: str, tmp_path: Path) -> None:
    obj, generator = pair.split("__")
    exp = load_experiment(obj, generator, budget)
    for method in exp["methods"]:
        data = train_config(exp["budgets"][budget], method, obj, generator, 0, budget, tmp_path / method,
                            tmp_path / "data")
        data["device"] = "cpu"  # the paper budget names cuda; this machine may have none
        cfg = TrainConfig.from_dict(data)
        assert cfg.method.name == method
        if method == "awac":
            assert cfg.method.train_freq == 1 and cfg.method.offline_steps == (25_000 if budget == "paper" else 5_000)
        elif method in ("rlpd", "ibrl"):
            published = {"rlpd": (1, 20, 20), "ibrl": (2, 5, 5)}[method]
            schedule = (cfg.method.train_freq, cfg.method.gradient_steps, cfg.method.actor_update_interval)
            assert schedule == (published if budget == "paper" else (10, 2, 2)) and cfg.method.critic_layer_norm
        else:
            assert cfg.method.train_freq == 10
        assert cfg.method.hidden_sizes == ((1024, 1024) if budget == "paper" else (256, 256))
    assert len(PAIRS) == 10


def test_a_variant_overrides_the_method_config_and_train_fields(tmp_path: Path) -> None:
    label, method, fields = parse_variant("gpayn_ln=gpayn:critic_layer_norm=true,reward=reference,initial_alpha=0.1")
    assert (label, method) == ("gpayn_ln", "gpayn")
    exp = load_experiment("004_sugar_box", "superquadric", "cpu")
    cfg = TrainConfig.from_dict(train_config(exp["budgets"]["cpu"], method, "004_sugar_box", "superquadric", 0, "cpu",
                                             tmp_path / label, tmp_path / "data", fields))
    assert cfg.method.critic_layer_norm and cfg.method.initial_alpha == 0.1 and cfg.reward == "reference"
    assert cfg.method.hidden_sizes == (256, 256)  # the budget's own settings stay
    assert parse_variant("small=sac:hidden_sizes=[64,64],tau=0.01")[2] == {"hidden_sizes": [64, 64], "tau": 0.01}
    for bad in ("gpayn_ln", "=gpayn:x=1", "a=gpayn:novalue", "a=gpayn:x=[1"):
        with pytest.raises(GpaynError, match="variant"):
            parse_variant(bad)
