"""Batched runs against a plain per-run loop, and the paper's Table 3 (c = 0)."""

from fault_tolerant_planner.core.joint_lock import healthy_mask
from fault_tolerant_planner.core.resolved_rate import rate_terms
from fault_tolerant_planner.core.simulation import (
    constant_table, function_table, healthy_runs, locked_runs)
from fault_tolerant_planner.core.trajectory import check_limits, simulate
import numpy as np
import pytest

TABLE_3_BEFORE = [7.891e-3, 1.940e-2, 3.682e-3, 5.114e-4, 2.774e-4, 6.048e-4, 0.0]


def _loop(arm, path, q0, c, locked, lock_step):
    """Straightforward eq. (18)-(19), one configuration at a time."""
    q, qd = np.array(q0, dtype=float), np.zeros(7)
    qs, qds = [q.copy()], [qd.copy()]
    for s in range(path.n_steps):
        mask = healthy_mask(7, locked if lock_step is not None and s >= lock_step else ())
        terms = rate_terms(arm, q, path.velocity[s], mask)
        qd = terms.task + c * terms.null
        q = q + qd * path.dt
        qs.append(q.copy())
        qds.append(qd.copy())
    return np.array(qs), np.array(qds)


@pytest.mark.parametrize('c, lock_step', [(0.0, 80), (-3e-4, 120), (5e-4, 3), (-6e-4, 239)])
def test_simulate_matches_a_plain_loop(arm, scenario_43, c, lock_step):
    path = scenario_43.path()
    q0 = scenario_43.start_configuration
    run = simulate(arm, path, q0, c, locked=(1,), lock_step=lock_step)
    qs, qds = _loop(arm, path, q0, c, (1,), lock_step)
    np.testing.assert_allclose(run.q, qs, atol=1e-12)
    np.testing.assert_allclose(run.qd[:-1], qds, atol=1e-12)
    # The locked joint holds its angle and gets no velocity after the lock.
    np.testing.assert_array_equal(run.q[lock_step:, 1], run.q[lock_step, 1])
    np.testing.assert_array_equal(run.qd[lock_step + 1:, 1], 0.0)
    np.testing.assert_allclose(run.jump, run.qd[lock_step + 1] - run.qd[lock_step])


def test_batched_runs_equal_single_runs(arm, scenario_43):
    path = scenario_43.path()
    q0 = scenario_43.start_configuration
    c = np.array([-5e-4, 0.0, 2e-4])
    steps = np.array([200, 10, 120])
    table = constant_table(c, path)
    healthy = healthy_runs(arm, path, q0, table)
    cont = locked_runs(arm, path, healthy.q[np.arange(3), steps], steps, healthy_mask(7, [1]),
                       table, record=True)
    for k in range(3):
        single = simulate(arm, path, q0, c[k], locked=(1,), lock_step=int(steps[k]))
        np.testing.assert_allclose(cont.lock_command[k], single.qd[steps[k] + 1], atol=1e-14)
        np.testing.assert_allclose(cont.max_deviation[k],
                                   np.abs(single.deviation[steps[k] + 1:]).max(axis=0))
        np.testing.assert_allclose(cont.qd[k, steps[k] + 1:], single.qd[steps[k] + 1:],
                                   atol=1e-12)


def test_lock_at_the_end_is_the_stop(arm, scenario_43):
    path = scenario_43.path()
    run = simulate(arm, path, scenario_43.start_configuration, 0.0, locked=(1,),
                   lock_step=path.n_steps)
    np.testing.assert_array_equal(run.qd[-1], 0.0)
    np.testing.assert_allclose(run.jump, -run.qd[path.n_steps])


def test_time_varying_c_table(arm, scenario_43):
    path = scenario_43.path()
    c_of_t = -5e-4 * np.sin(np.pi * path.times / path.duration)
    run = simulate(arm, path, scenario_43.start_configuration, c_of_t)
    qs, _ = _loop_time_varying(arm, path, scenario_43.start_configuration, c_of_t)
    np.testing.assert_allclose(run.q, qs, atol=1e-12)
    assert function_table(c_of_t, path)[0, -1] == 0.0
    with pytest.raises(ValueError, match='shape'):
        function_table(c_of_t[:-1], path)


def _loop_time_varying(arm, path, q0, c_of_t):
    q = np.array(q0, dtype=float)
    qs = [q.copy()]
    for s in range(path.n_steps):
        terms = rate_terms(arm, q, path.velocity[s], healthy_mask(7))
        q = q + (terms.task + c_of_t[s] * terms.null) * path.dt
        qs.append(q.copy())
    return np.array(qs), None


def test_table_3_before_compensation(scenario_42):
    """Table 1 read as standard DH reproduces Table 3's c = 0 column (joint 5 excepted)."""
    run = simulate(scenario_42.arm, scenario_42.path(), scenario_42.start_configuration, 0.0,
                   locked=(scenario_42.lock_index,), lock_step=scenario_42.lock_step)
    jump = np.abs(run.jump)
    for joint in (0, 1, 2, 3, 5):
        assert jump[joint] == pytest.approx(TABLE_3_BEFORE[joint], rel=0.01)
    assert np.linalg.norm(jump) == pytest.approx(2.128e-2, rel=0.01)
    assert jump[6] < 1e-12
    # Joint 5: the paper's 2.774e-4 is inconsistent with its other rows; ours is 1.77e-4.
    assert jump[4] == pytest.approx(1.773e-4, rel=0.01)
    # Accelerations of Table 3 are the jumps over dt = 0.05 s.
    np.testing.assert_allclose(jump[:4] / 0.05, [1.578e-1, 3.880e-1, 7.364e-2, 1.023e-2],
                               rtol=0.01)


def test_limits_report(arm, scenario_42):
    run = simulate(arm, scenario_42.path(), scenario_42.start_configuration, 1.5e-3,
                   locked=(1,), lock_step=200)
    report = check_limits(arm, run)
    # The first command jumps from rest by c * null; it breaks the 0.5 rad/s^2 limit here.
    assert not report.ok and report.acceleration_exceeded.any()
    calm = check_limits(arm, simulate(arm, scenario_42.path(),
                                      scenario_42.start_configuration, 0.0, locked=(1,),
                                      lock_step=200))
    assert calm.ok
    np.testing.assert_allclose(calm.max_speed, np.abs(simulate(
        arm, scenario_42.path(), scenario_42.start_configuration, 0.0, locked=(1,),
        lock_step=200).qd).max(axis=0))
