"""IK reaches palm-down targets over the table, respects joint limits, and reports failure out of reach."""

from __future__ import annotations

import numpy as np
import pytest

from envs import constants as C
from envs.ik import ArmIK

PALM_DOWN = np.column_stack([[-1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]])


@pytest.fixture(scope="module")
def ik() -> ArmIK:
    return ArmIK()


def _q0() -> np.ndarray:
    return np.array([C.INITIAL_QPOS[j] for j in C.IK_JOINTS])


@pytest.mark.parametrize("target", [(-0.30, 0.0, 1.05), (-0.35, 0.05, 1.10), (-0.40, -0.05, 1.05),
                                    (-0.30, 0.10, 1.02), (-0.38, 0.08, 1.12)])
def test_reaches_workspace_targets(ik: ArmIK, target: tuple[float, float, float]) -> None:
    ik.set_qpos(_q0())
    res = ik.solve_reset(np.array(target), PALM_DOWN)
    assert res.success and res.position_error < 0.005 and res.orientation_error < 0.05, res
    pos, rot = ik.forward(res.qpos)
    np.testing.assert_allclose(pos, target, atol=0.005)
    lo = np.array([C.JOINT_RANGE[j][0] for j in C.IK_JOINTS]) - 1e-6
    hi = np.array([C.JOINT_RANGE[j][1] for j in C.IK_JOINTS]) + 1e-6
    hi[0] = C.IK_TORSO_PITCH_MAX + 1e-6
    assert np.all(res.qpos >= lo) and np.all(res.qpos <= hi)


def test_tracks_small_steps_from_warm_start(ik: ArmIK) -> None:
    ik.set_qpos(_q0())
    start = np.array([-0.35, 0.0, 1.05])
    assert ik.solve_reset(start, PALM_DOWN).success
    for k in range(1, 51):  # 2 mm per step, as the policy's largest action
        res = ik.solve(start + np.array([0.0, 0.0, 0.002 * k]), PALM_DOWN)
        assert res.position_error < 0.002 and res.iterations <= 3


@pytest.mark.parametrize("target", [(-1.0, 0.0, 1.0), (0.3, 0.5, 0.5), (-0.3, 0.0, 1.6)])
def test_reports_failure_out_of_reach(ik: ArmIK, target: tuple[float, float, float]) -> None:
    ik.set_qpos(_q0())
    res = ik.solve_reset(np.array(target), PALM_DOWN)
    assert not res.success and res.position_error >= C.IK_FAILURE_RESIDUAL


def test_stats_count_solves_fallbacks_and_failures() -> None:
    ik = ArmIK()
    ik.set_qpos(_q0())
    start = np.array([-0.35, 0.0, 1.05])
    assert ik.solve_reset(start, PALM_DOWN).success
    assert ik.stats.resets == 1 and ik.stats.reset_qp_iterations > 0 and ik.stats.solves == 0
    for k in range(1, 11):
        assert not ik.solve(start + np.array([0.0, 0.0, 0.002 * k]), PALM_DOWN).fallback
    assert ik.stats.solves == 10 and ik.stats.fallbacks == 0 and ik.stats.failures == 0
    assert ik.stats.seconds > 0.0
    far = ik.solve(np.array([-1.0, 0.0, 1.0]), PALM_DOWN)  # 60+ cm away in one step: no way to reach it
    assert not far.success and far.fallback
    st = ik.stats
    assert st.solves == 11 and st.fallbacks == 1 and st.qp_iterations >= 1 and st.failures == 1
    assert st.rescues == 1  # a failing step gets the full QP schedule before it is reported
    assert st.fallback_rate == 1 / 11 and st.as_dict()["fallback_rate"] == 1 / 11
    before = ik.reset_stats()
    assert before.solves == 11 and before.failures == 1
    assert ik.stats.solves == 0 and ik.stats.fallbacks == 0 and ik.stats.seconds == 0.0 and ik.stats.resets == 0


def test_pushing_beyond_reach_respects_limits_and_fails_only_at_3cm() -> None:
    """A target pushed 2 mm per step away from the shoulder, as a policy against the reach limit: the QP fallback
    takes over, stays cheap (it stops at its first iteration without gain), the joint limits hold, and the step is a
    failure exactly when the residual reaches 3 cm."""
    ik = ArmIK()
    ik.set_qpos(_q0())
    start = np.array([-0.35, 0.05, 1.05])
    assert ik.solve_reset(start, PALM_DOWN).success
    ik.reset_stats()
    lo, hi = ik._q_lo - 1e-9, ik._q_hi + 1e-9
    direction = np.array([-1.0, 1.0, 0.3]) / np.linalg.norm([-1.0, 1.0, 0.3])
    for k in range(1, 400):
        res = ik.solve(start + 0.002 * k * direction, PALM_DOWN)
        assert np.all(res.qpos >= lo) and np.all(res.qpos <= hi)
        assert res.success == (res.position_error < C.IK_FAILURE_RESIDUAL)
        pos, _ = ik.forward(res.qpos)
        assert abs(np.linalg.norm(pos - (start + 0.002 * k * direction)) - res.position_error) < 1e-9
        np.testing.assert_allclose(ik.qpos, res.qpos)  # the warm start is the returned solution
        if not res.success:
            break
    else:
        pytest.fail("a target 80 cm away was reported reachable")
    st = ik.stats
    assert st.fallbacks >= 5 and st.failures == 1
    assert (st.qp_iterations - 30 * st.rescues) / st.fallbacks <= 6
