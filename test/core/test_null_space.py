"""
Compensation over the whole null space: the policies, their runs and their evaluation.

Checked against independent computations: numpy's pseudoinverse of the Jacobian of
:mod:`kinematics` (the reduced solutions, the task equation J qd = xd), a plain replay of a
policy's commands with the reduced min-norm command from numpy at the lock (the jumps), the
c = 0 sweep of :mod:`sweep` and finite differences of the risk (the optimum).
"""

from conftest import REPO
from fault_tolerant_planner.core import kinematics as kin
from fault_tolerant_planner.core.null_space import NullSpacePolicy, policy_run, risk_optimum
from fault_tolerant_planner.core.policy_search import (
    evaluate_policy, evaluate_zero, MIN_GAIN, search_policy)
from fault_tolerant_planner.core.scenario import load_scenario
from fault_tolerant_planner.core.sweep import lock_sweep
import numpy as np
import pytest

JOINT_2 = 1
FIVE = (0, 1, 2, 4, 5)          # joint_1, 2, 3, 5, 6 of the SSRMS arm


def _risk(x, points, weights, risk):
    """R_kappa at x, straight from its definition (no smoothing), rad/s."""
    d = np.linalg.norm(x - points, axis=1)
    if risk == 0.0:
        return float(weights @ d)
    beta = risk / np.linalg.norm(points - weights @ points, axis=1).max()
    return float(np.log(weights @ np.exp(beta * d)) / beta)


@pytest.mark.parametrize('risk', [0.0, 1.0, 10.0, 100.0])
def test_risk_optimum_is_a_minimum_in_the_hull(risk):
    rng = np.random.default_rng(3)
    points = rng.normal(size=(5, 7))
    weights = rng.uniform(0.5, 1.5, 5)
    weights /= weights.sum()
    x = risk_optimum(points, weights, risk)
    value = _risk(x, points, weights, risk)
    # No nearby point, in any direction, does better (a convex function's minimum).
    for direction in rng.normal(size=(40, 7)):
        step = 1e-4 * direction / np.linalg.norm(direction)
        assert _risk(x + step, points, weights, risk) >= value - 1e-12
    # The minimiser of a function of the distances lies in the points' affine hull.
    offsets = points[1:] - points[0]
    coefficients, *_ = np.linalg.lstsq(offsets.T, x - points[0], rcond=None)
    np.testing.assert_allclose(points[0] + offsets.T @ coefficients, x, atol=1e-9)


def test_large_risk_approaches_the_smallest_enclosing_ball():
    rng = np.random.default_rng(4)
    points = rng.normal(size=(6, 7))
    weights = np.full(6, 1 / 6)
    worst = np.linalg.norm(risk_optimum(points, weights, 1000.0) - points, axis=1).max()
    mean_point = np.linalg.norm(risk_optimum(points, weights, 0.0) - points, axis=1).max()
    centroid = np.linalg.norm(points.mean(axis=0) - points, axis=1).max()
    assert worst < min(mean_point, centroid)


def test_one_candidate_is_its_own_solution_bit_for_bit():
    point = np.random.default_rng(5).normal(size=(1, 7))
    assert np.array_equal(risk_optimum(point, np.ones(1), 0.0), point[0])
    policy = NullSpacePolicy((3,), np.ones(1))
    assert policy.name == 'exclude'
    assert np.array_equal(policy.command(np.zeros(7), point), point[0])


@pytest.mark.parametrize('fields, match', [
    ({'candidates': (), 'weights': np.ones(0)}, 'candidate'),
    ({'candidates': (1, 2), 'weights': np.ones(1)}, 'one weight per candidate'),
    ({'candidates': (1,), 'weights': np.array([-1.0])}, 'weights must be'),
    ({'candidates': (1,), 'weights': np.ones(1), 'share': 1.5}, 'share in'),
    ({'candidates': (1,), 'weights': np.ones(1), 'risk': -1.0}, 'risk must be'),
])
def test_bad_policies_are_refused_naming_the_field(fields, match):
    with pytest.raises(ValueError, match=match):
        NullSpacePolicy(**fields)


def _pinv_task(model, q, xd, locked):
    """pad((^kJ)^+ xd) from numpy's pseudoinverse, rad/s."""
    healthy = np.ones(model.n_joints, bool)
    healthy[list(locked)] = False
    jac = kin.position_jacobian(model, q)[:, healthy]
    out = np.zeros(model.n_joints)
    out[healthy] = np.linalg.pinv(jac) @ xd
    return out


def test_policy_commands_solve_the_task(scenario_43):
    sc = scenario_43
    path = sc.path()
    made = policy_run(sc.arm, path, sc.start_configuration,
                      NullSpacePolicy(FIVE, np.ones(5), risk=10.0, share=0.5)).run
    for s in range(0, path.n_steps, 17):
        jac = kin.position_jacobian(sc.arm, made.q[0, s])
        np.testing.assert_allclose(jac @ made.qd[0, s + 1], path.velocity[s], rtol=0,
                                   atol=1e-9 * max(np.abs(path.velocity).max(), 1e-3))


def test_exclusion_lock_changes_no_command(scenario_43):
    # The reduced arm's solution all along: a lock of that joint at any step switches to
    # exactly the command the lock-free run sends next, bit for bit; the joint never moves.
    sc = scenario_43
    path = sc.path()
    figures = evaluate_policy(sc.arm, path, sc.start_configuration,
                              NullSpacePolicy((JOINT_2,), np.ones(1)), sc.position_threshold)
    sweep = figures.sweeps[JOINT_2]
    np.testing.assert_array_equal(sweep.jump, sweep.healthy_qd[2:] - sweep.healthy_qd[1:-1])
    assert figures.mean_added_jump == 0.0 and figures.worst_added_jump == 0.0
    assert np.all(sweep.healthy_qd[:, JOINT_2] == 0.0)
    assert figures.feasible


def test_policy_jumps_agree_with_an_independent_replay(scenario_43):
    sc = scenario_43
    path, q0 = sc.path(), sc.start_configuration
    policy = NullSpacePolicy(FIVE, np.ones(5), risk=3.0, share=0.75)
    figures = evaluate_policy(sc.arm, path, q0, policy, sc.position_threshold)
    qd = figures.sweeps[FIVE[0]].healthy_qd
    for k in FIVE:
        for f in (1, 37, 120, 201, path.n_steps):
            # Replay the policy's commands from q0 (eq. 19), then the reduced min-norm
            # command of numpy's pseudoinverse at q_f.
            q = q0 + np.cumsum(qd[1:f + 1], axis=0)[-1] * path.dt
            lock_command = _pinv_task(sc.arm, q, path.velocity[f], (k,))
            np.testing.assert_allclose(figures.sweeps[k].jump[f - 1], lock_command - qd[f],
                                       rtol=0, atol=1e-9)


def test_c0_figures_are_the_c0_sweeps(scenario_43):
    sc = scenario_43
    path, q0 = sc.path(), sc.start_configuration
    zero = evaluate_zero(sc.arm, path, q0, FIVE, np.full(5, 0.2), sc.position_threshold)
    sweeps = [lock_sweep(sc.arm, path, q0, np.zeros(path.n_steps + 1), (k,)) for k in FIVE]
    assert zero.mean_jump == pytest.approx(np.mean([s.average_jump for s in sweeps]),
                                           rel=1e-12)
    assert zero.worst_jump == max(float(s.jump_norm.max()) for s in sweeps)
    # The figures of the issue that asked for the comparison (5.49e-2, 0.283 in closed loop).
    assert zero.mean_jump == pytest.approx(5.47e-2, rel=0.01)
    assert zero.worst_jump == pytest.approx(0.281, rel=0.01)


@pytest.mark.parametrize('objective', ['mean', 'worst', 'balanced'])
def test_search_never_returns_worse_than_c0_on_its_objective(scenario_43, objective):
    sc = scenario_43
    path, q0 = sc.path(), sc.start_configuration
    weights = np.full(5, 0.2)
    zero = evaluate_zero(sc.arm, path, q0, FIVE, weights, sc.position_threshold)
    found = search_policy(sc.arm, path, q0, FIVE, weights, sc.position_threshold, objective,
                          zero=zero)
    assert found.policy is not None and found.feasible
    assert found.objective(objective, zero) < (1 - MIN_GAIN) * zero.objective(objective, zero)
    # No policy tried beats c = 0 when c = 0 is the only one tried: c = 0 with the reason.
    none = search_policy(sc.arm, path, q0, FIVE, weights, sc.position_threshold, objective,
                         zero=zero, policies=[NullSpacePolicy(FIVE, weights, share=0.0)])
    assert none.policy is None and 'no policy beats c = 0' in none.fallback


def test_panda_exclusion_of_the_elbow():
    sc = load_scenario(REPO / 'config' / 'scenario_panda.yaml')
    k = sc.arm.joint_index('panda_joint4')
    figures = evaluate_policy(sc.arm, sc.path(), sc.start_configuration,
                              NullSpacePolicy((k,), np.ones(1)), sc.position_threshold)
    assert figures.feasible and figures.worst_added_jump == 0.0
