"""The loss functions as specifications, on hand-made tensors."""

from __future__ import annotations

import math

import pytest
import torch

from gpayn_policies.methods import awac, oerld, sac

GAMMA = 0.99


def test_terminal_and_truncated_targets_differ_exactly_by_the_bootstrap_term() -> None:
    reward = torch.tensor([1.0, 1.0])
    next_q = torch.tensor([[5.0, 5.0], [3.0, 3.0]])  # (n_critics, B): min is 3
    next_log_prob = torch.tensor([-2.0, -2.0])
    alpha = 0.5
    # row 0 terminated (MDP end), row 1 only truncated by a time limit (not terminated)
    terminated = torch.tensor([True, False])
    y = sac.critic_target(reward, terminated, next_q, next_log_prob, alpha, GAMMA)
    soft_value = 3.0 - alpha * -2.0
    assert y[0].item() == pytest.approx(1.0)
    assert y[1].item() == pytest.approx(1.0 + GAMMA * soft_value)
    assert (y[1] - y[0]).item() == pytest.approx(GAMMA * soft_value)


def test_critic_target_uses_the_ensemble_minimum_and_zero_alpha_drops_entropy() -> None:
    next_q = torch.tensor([[1.0, -4.0], [2.0, -5.0]])
    y = sac.critic_target(torch.zeros(2), torch.zeros(2, dtype=torch.bool), next_q, torch.tensor([7.0, 7.0]), 0.0, 1.0)
    torch.testing.assert_close(y, torch.tensor([1.0, -5.0]))


def test_critic_loss_is_half_the_sum_of_per_critic_mse() -> None:
    q = torch.tensor([[1.0, 2.0], [0.0, 4.0]])
    target = torch.tensor([0.0, 2.0])
    expected = 0.5 * ((1.0 + 0.0) / 2 + (0.0 + 4.0) / 2)
    assert sac.critic_loss(q, target).item() == pytest.approx(expected)


def test_actor_loss_takes_min_q_and_weights_log_prob_by_alpha() -> None:
    log_prob = torch.tensor([-1.0, 1.0])
    q_pi = torch.tensor([[2.0, 0.0], [1.0, 3.0]])
    assert sac.actor_loss(log_prob, q_pi, 0.2).item() == pytest.approx(((0.2 * -1 - 1.0) + (0.2 * 1 - 0.0)) / 2)


def test_alpha_loss_lowers_alpha_when_entropy_is_above_target() -> None:
    log_alpha = torch.zeros((), requires_grad=True)
    high_entropy_log_prob = torch.tensor([-10.0, -12.0])  # entropy ~11 > target -3
    sac.alpha_loss(log_alpha, high_entropy_log_prob, target_entropy=-3.0).backward()
    assert log_alpha.grad.item() > 0  # gradient descent decreases log alpha


def test_q_filter_keeps_only_rows_where_critic_prefers_the_demo_action() -> None:
    # min over critics: demo [1, 5, -2, 0], policy [2, 4, -3, 0]
    q_demo = torch.tensor([[1.0, 6.0, -2.0, 0.0], [3.0, 5.0, 9.0, 1.0]])
    q_pi = torch.tensor([[2.0, 4.0, -3.0, 0.0], [2.5, 8.0, 0.0, 0.0]])
    mask = oerld.q_filter(q_demo, q_pi)
    assert mask.tolist() == [False, True, True, False]  # ties do not pass


def test_filtered_bc_counts_masked_rows_as_zeros_in_the_mean() -> None:
    pi_action = torch.tensor([[0.5, 0.5], [1.0, -1.0], [0.0, 0.0]], requires_grad=True)
    demo_action = torch.tensor([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]])
    mask = torch.tensor([False, True, True])
    loss = oerld.filtered_bc_loss(pi_action, demo_action, mask)
    assert loss.item() == pytest.approx((0 + 0 + 1 + 1 + 1 + 1) / (3 * 2))
    loss.backward()
    assert pi_action.grad[0].abs().sum().item() == 0.0
    assert pi_action.grad[1].abs().sum().item() > 0.0


def test_oerld_actor_loss_adds_weighted_bc() -> None:
    assert oerld.actor_loss(torch.tensor(2.0), torch.tensor(0.5), 10.0).item() == pytest.approx(7.0)


def test_awac_weights_are_batch_size_times_normalised_exp_advantage() -> None:
    q_data = torch.tensor([[1.0, 2.0, 0.0, -1.0], [1.5, 2.0, 3.0, -2.0]])
    q_pi = torch.tensor([[0.0, 2.5, 0.0, -1.0], [0.5, 3.0, 1.0, -1.0]])
    lam = 0.3
    adv = awac.advantage(q_data, q_pi)
    torch.testing.assert_close(adv, torch.tensor([1.0 - 0.0, 2.0 - 2.5, 0.0 - 0.0, -2.0 - -1.0]))
    weights = awac.advantage_weights(adv, lam)
    exp = [math.exp(a / lam) for a in adv.tolist()]
    expected = [4 * e / sum(exp) for e in exp]
    torch.testing.assert_close(weights, torch.tensor(expected))
    assert weights.mean().item() == pytest.approx(1.0)


def test_awac_actor_loss_is_summed_weighted_negative_log_likelihood_without_weight_gradient() -> None:
    log_prob = torch.tensor([-1.0, -3.0], requires_grad=True)
    weights = torch.tensor([1.5, 0.5], requires_grad=True)
    loss = awac.actor_loss(log_prob, weights)
    assert loss.item() == pytest.approx(-(1.5 * -1.0 + 0.5 * -3.0))  # d3rlpy sums over the batch
    loss.backward()
    assert weights.grad is None
    torch.testing.assert_close(log_prob.grad, torch.tensor([-1.5, -0.5]))
