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


def _random_targets(rng: np.random.Generator, n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    from envs.rotations import ypr_to_matrix

    return [(rng.uniform([-0.5, -0.3, 0.6], [0.0, 0.4, 1.3]), ypr_to_matrix(rng.uniform(-3.0, 3.0, 3)))
            for _ in range(n)]


def test_fast_qp_step_is_mink_solve_ik_bit_for_bit() -> None:
    """``QPStep.velocity`` returns exactly mink's ``solve_ik`` velocity: inside the limits, on them, posture
    targets zero or not, reachable and unreachable targets."""
    import mink

    ik = ArmIK()
    assert ik.fast_qp
    rng = np.random.default_rng(0)
    lo, hi = ik._q_lo, ik._q_hi
    for i, (pos, rot) in enumerate(_random_targets(rng, 400)):
        q = rng.uniform(lo, hi)
        if i % 3 == 0:  # some joints exactly at a limit
            k = rng.integers(0, len(q), 3)
            q[k] = np.where(rng.random(3) < 0.5, lo[k], hi[k])
        ik.set_qpos(q)
        ik.task.set_target(mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(rot), pos))
        ik.posture.set_target(np.zeros(len(q)) if i % 2 else rng.uniform(lo, hi))
        expected = mink.solve_ik(ik.configuration, [ik.task, ik.posture], 1.0, solver="daqp", damping=1e-4,
                                 limits=ik.limits)
        np.testing.assert_array_equal(ik._qp.velocity(ik.configuration), expected)
        np.testing.assert_array_equal(ik._qp.velocity(ik.configuration, *ik._qp.frame_error(ik.configuration)),
                                      expected)


def test_fast_qp_solves_are_mink_solves_bit_for_bit() -> None:
    """``solve_reset`` and the fallback of ``solve`` end where they end with mink's QP: same joints, residuals,
    iteration counts and warm start."""
    fast, slow = ArmIK(), ArmIK()
    slow.fast_qp = False
    rng = np.random.default_rng(1)
    for i, (pos, rot) in enumerate(_random_targets(rng, 60)):
        q0 = np.clip(_q0() + rng.normal(0.0, 0.3, len(_q0())), fast._q_lo, fast._q_hi) if i % 2 else _q0()
        fast.set_qpos(q0)
        slow.set_qpos(q0)
        a, b = fast.solve_reset(pos, rot), slow.solve_reset(pos, rot)
        np.testing.assert_array_equal(a.qpos, b.qpos)
        assert (a.position_error, a.orientation_error, a.iterations) == (b.position_error, b.orientation_error,
                                                                         b.iterations)
        np.testing.assert_array_equal(fast.qpos, slow.qpos)
        step = rng.normal(0.0, 0.02, 3)  # per-step solves, some of them falling back to the QP
        a, b = fast.solve(pos + step, rot), slow.solve(pos + step, rot)
        np.testing.assert_array_equal(a.qpos, b.qpos)
        assert (a.fallback, a.iterations) == (b.fallback, b.iterations)
    assert fast.stats.qp_iterations == slow.stats.qp_iterations > 0
