"""SACConfig: paper defaults and validation messages that name the field."""

from __future__ import annotations

import pytest

from gpayn_policies.config import SACConfig
from gpayn_policies.errors import PolicyConfigError


def test_defaults_are_the_paper_values() -> None:
    cfg = SACConfig()
    assert (cfg.actor_lr, cfg.critic_lr, cfg.alpha_lr) == (3e-4, 3e-4, 3e-4)
    assert (cfg.gamma, cfg.tau, cfg.batch_size, cfg.buffer_size) == (0.99, 0.005, 256, 1_000_000)
    assert cfg.hidden_sizes == (1024, 1024) and cfg.target_entropy == -15.0 and cfg.initial_alpha == 1.0
    assert (cfg.train_freq, cfg.gradient_steps, cfg.total_steps) == (10, 1, 5_000_000)
    assert (cfg.log_std_min, cfg.log_std_max) == (-20.0, 2.0)


def test_target_entropy_none_means_minus_action_dim() -> None:
    assert SACConfig(target_entropy=None).resolved_target_entropy(15) == -15.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"gamma": 1.5}, r"gamma must be in \(0, 1\]"),
        ({"actor_lr": 0.0}, "actor_lr must be > 0"),
        ({"batch_size": 256.0}, "batch_size must be an int"),
        ({"buffer_size": 10}, r"buffer_size \(10\) must be at least batch_size \(256\)"),
        ({"hidden_sizes": ()}, "hidden_sizes must be a non-empty tuple"),
        ({"log_std_min": 3.0}, r"log_std_min \(3.0\) must be below log_std_max"),
        ({"learning_starts": -1}, "learning_starts must be an int >= 0"),
    ],
)
def test_invalid_values_name_the_field(kwargs: dict, message: str) -> None:
    with pytest.raises(PolicyConfigError, match=message):
        SACConfig(**kwargs)
