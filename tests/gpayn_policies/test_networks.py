"""Networks: the vectorised twin critic is n ordinary MLPs; the actor's densities are consistent."""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F

from gpayn_policies.networks import ATANH_CLIP, SquashedGaussianActor, TwinCritic

from .conftest import ACTION_DIM, OBS_DIM


def _member_mlp(critic: TwinCritic, i: int, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
    """Member i evaluated as a plain Linear/ReLU stack on concat(obs, action)."""
    w1 = torch.cat([critic.in_obs[i], critic.in_action[i]])  # (D + A, H)
    h = torch.cat([obs, action], -1) @ w1 + critic.in_bias[i, 0]
    for w, b in zip(critic.weights, critic.biases, strict=True):
        h = F.relu(h) @ w[i] + b[i, 0]
    return h[:, 0]


def test_twin_critic_equals_independent_mlps_on_concatenated_input() -> None:
    torch.manual_seed(0)
    critic = TwinCritic(OBS_DIM, ACTION_DIM, (16, 8), n_critics=2)
    obs, action = torch.randn(5, OBS_DIM), torch.rand(5, ACTION_DIM) * 2 - 1
    q = critic(obs, action)
    assert q.shape == (2, 5)
    for i in range(2):
        torch.testing.assert_close(q[i], _member_mlp(critic, i, obs, action))


def test_layer_norm_critic_equals_mlps_with_layer_norm_before_each_relu() -> None:
    torch.manual_seed(0)
    critic = TwinCritic(OBS_DIM, ACTION_DIM, (16, 8), n_critics=2, layer_norm=True)
    with torch.no_grad():
        for p in (*critic.norm_scales, *critic.norm_shifts):
            p.uniform_(0.5, 1.5)
    obs, action = torch.randn(5, OBS_DIM) * 10, torch.rand(5, ACTION_DIM) * 2 - 1
    q = critic(obs, action)
    for i in range(2):
        w1 = torch.cat([critic.in_obs[i], critic.in_action[i]])
        h = torch.cat([obs, action], -1) @ w1 + critic.in_bias[i, 0]
        for j, (w, b) in enumerate(zip(critic.weights, critic.biases, strict=True)):
            h = F.layer_norm(h, (h.shape[-1],), critic.norm_scales[j][i, 0], critic.norm_shifts[j][i, 0])
            h = F.relu(h) @ w[i] + b[i, 0]
        torch.testing.assert_close(q[i], h[:, 0])
    plain = TwinCritic(OBS_DIM, ACTION_DIM, (16, 8), n_critics=2)
    assert set(critic.state_dict()) - set(plain.state_dict()) == {
        "norm_scales.0", "norm_scales.1", "norm_shifts.0", "norm_shifts.1"}


def test_twin_critic_scores_several_action_sets_like_separate_calls() -> None:
    critic = TwinCritic(OBS_DIM, ACTION_DIM, (16,), generator=torch.Generator().manual_seed(1))
    obs = torch.randn(4, OBS_DIM)
    actions = torch.rand(3, 4, ACTION_DIM)
    q = critic(obs, actions)
    assert q.shape == (2, 3, 4)
    for k in range(3):
        torch.testing.assert_close(q[:, k], critic(obs, actions[k]))


def test_detached_critic_passes_gradients_to_the_action_only() -> None:
    critic = TwinCritic(OBS_DIM, ACTION_DIM, (16, 16))
    action = torch.zeros(4, ACTION_DIM, requires_grad=True)
    critic(torch.randn(4, OBS_DIM), action, detach_params=True).sum().backward()
    assert action.grad is not None and action.grad.abs().sum() > 0
    assert all(p.grad is None for p in critic.parameters())


def test_init_matches_nn_linear_bounds() -> None:
    critic = TwinCritic(100, 20, (64, 64))
    assert critic.in_obs.abs().max() <= 1 / math.sqrt(120)
    assert critic.weights[0].abs().max() <= 1 / math.sqrt(64)


def test_actor_sample_log_prob_matches_log_prob_of_the_same_action() -> None:
    actor = SquashedGaussianActor(OBS_DIM, ACTION_DIM, (32,), generator=torch.Generator().manual_seed(0))
    obs = torch.randn(64, OBS_DIM)
    sample = actor.sample(obs, torch.Generator().manual_seed(1))
    assert sample.action.abs().max() < 1
    inside = (sample.action.abs() < ATANH_CLIP).all(dim=-1)  # beyond the clip log_prob scores the clipped action
    assert inside.sum() > 50
    torch.testing.assert_close(actor.log_prob(obs, sample.action)[inside], sample.log_prob[inside], atol=2e-3,
                               rtol=1e-4)


def test_actor_log_prob_matches_change_of_variables_with_torch_distributions() -> None:
    actor = SquashedGaussianActor(OBS_DIM, ACTION_DIM, (32,))
    obs, action = torch.randn(8, OBS_DIM), torch.rand(8, ACTION_DIM) * 1.8 - 0.9
    mu, log_std = actor(obs)
    u = torch.atanh(action)
    expected = torch.distributions.Normal(mu, log_std.exp()).log_prob(u).sum(-1) - torch.log1p(-action**2).sum(-1)
    torch.testing.assert_close(actor.log_prob(obs, action), expected, atol=1e-4, rtol=1e-4)


def test_deterministic_action_is_tanh_of_the_mean_and_log_std_is_clamped() -> None:
    actor = SquashedGaussianActor(OBS_DIM, ACTION_DIM, (8,), log_std_min=-1.0, log_std_max=0.5)
    with torch.no_grad():
        actor.head.bias[ACTION_DIM:] = 100.0
    obs = torch.randn(3, OBS_DIM)
    mu, log_std = actor(obs)
    torch.testing.assert_close(actor.deterministic(obs), torch.tanh(mu))
    assert torch.all(log_std == 0.5)


def test_numpy_actor_samples_what_the_agent_samples_and_follows_in_place_refreshes() -> None:
    from gpayn_policies.networks import acting_copy
    from gpayn_policies.numpy_actor import NumpyActor

    torch.manual_seed(0)
    actor = acting_copy(SquashedGaussianActor(OBS_DIM, ACTION_DIM, (32, 16), matmul_dtype=torch.bfloat16))
    fast = NumpyActor.of(actor)
    assert fast is not None
    obs = torch.randn(3, OBS_DIM)

    def both() -> tuple[torch.Tensor, torch.Tensor]:
        gen = torch.Generator().manual_seed(7)
        mu, log_std = actor(obs)
        want = torch.tanh(mu + log_std.exp() * torch.randn(mu.shape, generator=gen))
        got = torch.from_numpy(fast.sample(obs.numpy(), torch.Generator().manual_seed(7)))
        return want, got

    want, got = both()
    assert got.dtype == torch.float32 and got.shape == (3, ACTION_DIM)
    torch.testing.assert_close(got, want, atol=1e-6, rtol=0)
    with torch.no_grad():  # the learner refreshes the acting copy in place
        for p in actor.parameters():
            p.mul_(-0.5)
    want2, got2 = both()
    torch.testing.assert_close(got2, want2, atol=1e-6, rtol=0)
    assert not torch.allclose(got2, got)
    # a mixed-precision (not acting-copy) actor, or one on another dtype, keeps the torch path
    assert NumpyActor.of(SquashedGaussianActor(OBS_DIM, ACTION_DIM, (64, 64), matmul_dtype=torch.bfloat16)) is None
    assert NumpyActor.of(actor.double()) is None
