"""Every shipped experiment config gives a valid training config for every method and budget."""

from __future__ import annotations

from pathlib import Path

import pytest

from gpayn_policies.experiment import CONFIG_DIR, load_experiment, train_config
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
        assert cfg.sac.method == method
        if method == "awac":
            assert cfg.sac.train_freq == 1 and cfg.sac.offline_steps == (25_000 if budget == "paper" else 5_000)
        else:
            assert cfg.sac.train_freq == 10
        assert cfg.sac.hidden_sizes == ((1024, 1024) if budget == "paper" else (256, 256))
    assert len(PAIRS) == 10
