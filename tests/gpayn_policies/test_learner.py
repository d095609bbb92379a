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


def _train(kind: type, rounds: int = 12) -> tuple[SACAgent, torch.Tensor, dict]:
    agent = _agent()
    learner = kind()
    learner.attach(agent)
    acted = []
    try:
        for i in range(rounds):
            learner.submit([(make_batch(32, seed=i), None), (make_batch(32, seed=100 + i), None)])
            acted.append(parameters_to_vector(learner.acting_actor.parameters()).clone())
        learner.sync(full=True)
    finally:
        learner.close()
    return agent, torch.stack(acted), dict(learner.metrics)


def test_process_learner_equals_thread_learner() -> None:
    a, acted_a, metrics_a = _train(ThreadLearner)
    b, acted_b, metrics_b = _train(ProcessLearner)
    assert torch.equal(acted_a, acted_b)  # the acting copy lags by one round in both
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
