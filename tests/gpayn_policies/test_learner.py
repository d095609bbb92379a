"""The learners: a learner process takes exactly the steps the in-process thread takes, and reports its errors."""

from __future__ import annotations

import pytest
import torch
from torch.nn.utils import parameters_to_vector

from gpayn_policies.agent import SACAgent
from gpayn_policies.errors import NonFiniteLossError
from gpayn_policies.learner import ProcessLearner, ThreadLearner, make_learner
from gpayn_policies.methods import make_config
from tests.gpayn_policies.conftest import make_batch


def _agent() -> SACAgent:
    return SACAgent(7, 3, make_config("gpayn", hidden_sizes=(32, 32), batch_size=32), seed=0)


def _round(i: int) -> list:
    return [(make_batch(32, seed=i), None), (make_batch(32, seed=100 + i), None)]


def _train(kind: type, rounds: int = 12, lag: int = 1) -> tuple[SACAgent, torch.Tensor, dict]:
    agent = _agent()
    learner = kind(lag=lag)
    learner.attach(agent)
    acted = []
    try:
        for i in range(rounds):
            learner.submit(_round(i))
            acted.append(parameters_to_vector(learner.acting_actor.parameters()).clone())
        learner.sync(full=True)
    finally:
        learner.close()
    return agent, torch.stack(acted), dict(learner.metrics)


@pytest.mark.parametrize("lag", [1, 3])
def test_process_learner_equals_thread_learner(lag: int) -> None:
    a, acted_a, metrics_a = _train(ThreadLearner, lag=lag)
    b, acted_b, metrics_b = _train(ProcessLearner, lag=lag)
    assert torch.equal(acted_a, acted_b)  # the acting copy lags by the same rounds in both
    assert not torch.equal(acted_b[0], acted_b[-1])
    for x, y in zip(a.state_dict().items(), b.state_dict().items(), strict=True):
        if isinstance(x[1], dict):
            continue
        assert torch.equal(torch.as_tensor(x[1]), torch.as_tensor(y[1])), x[0]
    assert a.num_updates == b.num_updates == 24
    assert metrics_a == metrics_b


def test_learner_process_reports_non_finite_losses() -> None:
    learner = ProcessLearner()
    learner.attach(_agent())
    bad = make_batch(32)
    bad = type(bad)(bad.obs, bad.action, bad.reward * float("nan"), bad.next_obs, bad.terminated, bad.truncated,
                    bad.is_demo)
    try:
        learner.submit([(bad, None)])
        with pytest.raises(NonFiniteLossError):
            learner.sync()
    finally:
        learner.close()


def test_make_learner_picks_a_process_on_cpu_and_rejects_unknown_kinds() -> None:
    cfg = _agent().cfg
    learner = make_learner(None, cfg, "cpu", threads=1)
    assert learner.where == "process"
    learner.close()
    assert make_learner(None, cfg, "cuda", threads=1).where == "thread"
    with pytest.raises(ValueError, match="thread or process"):
        make_learner("gpu", cfg, "cpu", threads=1)


def test_acting_actor_is_the_actor_after_the_round_lag_rounds_back() -> None:
    """With lag L, the actor that acts after submitting round k is the one right after round k - L (the initial one
    for k < L): computed here by running the rounds one by one on a second agent."""
    lag, rounds = 3, 8
    reference = _agent()
    after = [parameters_to_vector(reference.actor.parameters()).detach().clone()]  # after[j]: after j rounds
    for i in range(rounds):
        for batch, demo in _round(i):
            reference.update(batch, demo)
        after.append(parameters_to_vector(reference.actor.parameters()).detach().clone())
    _, acted, _ = _train(ProcessLearner, rounds=rounds, lag=lag)
    for k in range(rounds):
        assert torch.equal(acted[k], after[max(k + 1 - lag, 0)]), k
