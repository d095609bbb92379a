"""bf16 matmuls (``SACConfig.matmul_precision="bf16"``): only wide layers, fp32 parameters and gradients, updates
close to fp32."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from gpayn_policies.agent import SACAgent
from gpayn_policies.config import SACConfig
from gpayn_policies.errors import PolicyConfigError
from gpayn_policies.methods import make_config
from gpayn_policies.networks import SquashedGaussianActor, TwinCritic

from .conftest import ACTION_DIM, OBS_DIM, make_batch


# --- bf16 matmuls ------------------------------------------------------------------------------------------------
def test_bf16_runs_only_the_wide_layers_in_bf16() -> None:
    bf16 = torch.bfloat16
    critic = TwinCritic(OBS_DIM, ACTION_DIM, (64, 64), matmul_dtype=bf16)
    assert critic.in_dtype == torch.float32  # 7-wide observation part: fp32
    assert critic.layer_dtypes == [bf16, torch.float32]  # hidden 64 -> 64 in bf16, the Q head in fp32
    assert TwinCritic(100, ACTION_DIM, (64, 64), matmul_dtype=bf16).in_dtype == bf16
    actor = SquashedGaussianActor(OBS_DIM, ACTION_DIM, (64, 64), matmul_dtype=bf16)
    assert actor.trunk.layer_dtypes == [torch.float32, bf16]
    assert all(p.dtype == torch.float32 for p in [*critic.parameters(), *actor.parameters()])


def test_bf16_networks_match_fp32_within_bf16_rounding_and_give_fp32_gradients() -> None:
    g = torch.Generator().manual_seed(5)
    critic = TwinCritic(OBS_DIM, ACTION_DIM, (64, 64), generator=g)
    critic16 = TwinCritic(OBS_DIM, ACTION_DIM, (64, 64), matmul_dtype=torch.bfloat16)
    critic16.load_state_dict(critic.state_dict())
    actor = SquashedGaussianActor(OBS_DIM, ACTION_DIM, (64, 64), generator=g)
    actor16 = SquashedGaussianActor(OBS_DIM, ACTION_DIM, (64, 64), matmul_dtype=torch.bfloat16)
    actor16.load_state_dict(actor.state_dict())
    obs, action = torch.randn(32, OBS_DIM, generator=g), torch.rand(32, ACTION_DIM, generator=g) * 2 - 1

    q, q16 = critic(obs, action), critic16(obs, action)
    assert q16.dtype == torch.float32
    torch.testing.assert_close(q16, q, rtol=0.02, atol=0.02)
    q16.sum().backward()
    assert all(p.grad is not None and p.grad.dtype == torch.float32 for p in critic16.parameters())

    (mu, log_std), (mu16, log_std16) = actor(obs), actor16(obs)
    assert mu16.dtype == log_std16.dtype == torch.float32
    torch.testing.assert_close(mu16, mu, rtol=0.02, atol=0.02)
    torch.testing.assert_close(log_std16, log_std, rtol=0.02, atol=0.02)


@pytest.mark.parametrize("method", ["sac", "oerld", "awac"])
def test_bf16_agent_updates_stay_close_to_fp32(tiny_cfg: SACConfig, method: str) -> None:
    cfg = make_config(method, **{**dataclasses.asdict(tiny_cfg), "hidden_sizes": (64, 64)})
    ref = SACAgent(OBS_DIM, ACTION_DIM, cfg, seed=0)
    fast = SACAgent(OBS_DIM, ACTION_DIM, dataclasses.replace(cfg, matmul_precision="bf16"), seed=0)
    demo = make_batch(4, seed=9) if method == "oerld" else None
    for i in range(3):
        m_ref, m_fast = ref.update(make_batch(16, seed=i), demo), fast.update(make_batch(16, seed=i), demo)
    assert m_ref.keys() == m_fast.keys()
    for key in m_ref:
        assert m_fast[key] == pytest.approx(m_ref[key], rel=0.05, abs=0.05), key
    for p, q in zip(ref.critic.parameters(), fast.critic.parameters(), strict=True):
        # Adam's first steps move a weight by ~lr each whatever its gradient: 3 steps differ by at most 2 * 3 * lr
        torch.testing.assert_close(q, p, rtol=0, atol=6 * cfg.critic_lr)


def test_matmul_precision_is_validated() -> None:
    with pytest.raises(PolicyConfigError, match="matmul_precision"):
        SACConfig(matmul_precision="fp16")


def test_auto_precision_picks_bf16_only_on_cpus_with_bf16_units() -> None:
    from pathlib import Path

    from gpayn_policies.networks import resolve_precision

    cpuinfo = Path("/proc/cpuinfo")
    if not cpuinfo.is_file():
        pytest.skip("needs /proc/cpuinfo to know the CPU's units independently")
    flags = set(cpuinfo.read_text().split())
    expected = "bf16" if flags & {"amx_bf16", "amx_tile", "avx512_bf16"} else "fp32"
    assert resolve_precision("auto", "cpu") == expected
    assert resolve_precision("fp32", "cpu") == "fp32" and resolve_precision("bf16", "cpu") == "bf16"
    agent = SACAgent(OBS_DIM, ACTION_DIM, SACConfig(hidden_sizes=(64, 64), matmul_precision="auto"), seed=0)
    assert agent.matmul_precision == expected
