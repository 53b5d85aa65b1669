"""Online planner tick and its safety layer (pure core, no ROS)."""

from conftest import CONFIG
from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.coefficient_file import load_coefficient_file
from fault_tolerant_planner.core.kinematics import position_jacobian
from fault_tolerant_planner.core.online_planner import Mode, OnlinePlanner
from fault_tolerant_planner.core.safe_command import (
    damped_task_velocity, limit_scale, SafetySettings)
from fault_tolerant_planner.core.trajectory import simulate
import numpy as np
import pytest


def test_fed_the_model_configurations_it_reproduces_simulate(scenario_43):
    sc = scenario_43
    path = sc.path()
    ck = load_coefficient_file(CONFIG / 'ck_scenario_4_3_joint_2.yaml', scenario=sc)
    run = simulate(sc.arm, path, sc.start_configuration, ck.function(path.times), locked=(1,),
                   lock_step=120)
    planner = OnlinePlanner(sc.arm, path, ck.function, period_s=path.dt)
    for s in range(path.n_steps + 1):
        if s == 120:
            assert planner.set_locked({1}) and not planner.set_locked({1})
        command = planner.step(s, run.q[s])
        np.testing.assert_allclose(command.velocity, run.qd[s + 1], atol=1e-15)
        assert command.scale == 1.0
        np.testing.assert_allclose(command.desired_position, path.position[s], atol=1e-12)
        if s == 120:
            np.testing.assert_allclose(command.jump, run.jump, atol=1e-15)
        else:
            assert command.jump is None
        assert command.mode == (Mode.FINISHED if s == path.n_steps else
                                Mode.REDUCED if s >= 120 else Mode.TRACKING)


def test_too_few_healthy_joints_hold_still(scenario_43):
    planner = OnlinePlanner(scenario_43.arm, scenario_43.path(), lambda t: 0.0, period_s=0.05)
    planner.set_locked({0, 1, 2, 3, 4})
    command = planner.step(40, scenario_43.start_configuration)
    assert command.mode == Mode.INFEASIBLE and np.all(command.velocity == 0.0)
    assert '2 healthy joints' in command.reason
    with pytest.raises(ValueError):
        planner.set_locked({9})


def test_near_singular_jacobian_uses_damped_least_squares(scenario_43):
    sc = scenario_43
    planner = OnlinePlanner(sc.arm, sc.path(), lambda t: -5e-4, period_s=0.05,
                            safety=SafetySettings(singular_value_threshold=5.0,
                                                  max_damping=0.5))
    command = planner.step(80, sc.start_configuration)
    assert command.mode == Mode.DAMPED and 'damped least squares' in command.reason
    assert np.all(np.isfinite(command.velocity)) and command.c == 0.0
    _, xd = sc.path().at(80 * 0.05)
    jacobian = position_jacobian(sc.arm, sc.start_configuration)
    sigma = np.linalg.svd(jacobian, compute_uv=False)[-1]
    damping2 = (1 - (sigma / 5.0)**2) * 0.5**2
    expected = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + damping2 * np.eye(3), xd)
    # From rest the first command is also scaled to the acceleration limit.
    assert command.scale < 1.0
    np.testing.assert_allclose(command.velocity, command.scale * expected, atol=1e-14)
    assert command.sigma_min == pytest.approx(sigma)


def test_damped_least_squares_is_the_pseudoinverse_when_well_conditioned():
    rng = np.random.default_rng(2)
    jacobian, xd = rng.normal(size=(3, 6)), rng.normal(size=3)
    velocity, sigma_min, damping = damped_task_velocity(jacobian, xd, SafetySettings(
        singular_value_threshold=1e-3))
    assert damping == 0.0 and sigma_min > 1e-3
    np.testing.assert_allclose(velocity, np.linalg.pinv(jacobian) @ xd, atol=1e-12)
    singular = np.outer([1.0, 2.0, 3.0], np.ones(6))
    velocity, sigma_min, damping = damped_task_velocity(singular, xd, SafetySettings())
    assert sigma_min < 1e-12 and damping == pytest.approx(0.05)
    assert np.all(np.isfinite(velocity))


@pytest.mark.parametrize('seed', range(20))
def test_limit_scale_keeps_direction_and_meets_the_limits(seed):
    rng = np.random.default_rng(seed)
    velocity, previous = rng.normal(size=7) * 0.2, rng.normal(size=7) * 0.01
    vmax, step = np.full(7, 0.1), np.full(7, 0.025)
    s = limit_scale(velocity, previous, vmax, step)
    assert 0.0 <= s <= 1.0
    scaled = s * velocity
    assert np.all(np.abs(scaled) <= vmax + 1e-12)
    if np.all(np.abs(previous) <= step):          # then s = 0 is feasible, so some s is
        assert np.all(np.abs(scaled - previous) <= step + 1e-12)
        # and it is the largest: a little more breaks a limit
        bigger = min(s * 1.001 + 1e-9, 1.0)
        if bigger > s:
            assert (np.any(np.abs(bigger * velocity) > vmax)
                    or np.any(np.abs(bigger * velocity - previous) > step))


def test_limit_scale_is_one_within_limits():
    assert limit_scale(np.full(7, 0.01), np.full(7, 0.005), np.full(7, 0.1),
                       np.full(7, 0.025)) == 1.0


def test_limits_scale_the_command_and_say_so(scenario_43, arm):
    sc = scenario_43
    tight = ArmModel(name='tight', convention=arm.convention, joint_names=arm.joint_names,
                     theta=arm.theta, d=arm.d, a=arm.a, alpha=arm.alpha,
                     velocity_limit=0.02, acceleration_limit=0.5)
    planner = OnlinePlanner(tight, sc.path(), lambda t: 0.0, period_s=0.05)
    q = sc.start_configuration
    for tick in range(120):
        command = planner.step(tick, q)
        q = q + command.velocity * 0.05
        assert np.all(np.abs(command.velocity) <= 0.02 + 1e-12)
    assert command.scale < 1.0 and 'scaled' in command.reason


def test_stale_hold_and_resume_within_the_step_limit(scenario_43):
    sc = scenario_43
    planner = OnlinePlanner(sc.arm, sc.path(), lambda t: 0.0, period_s=0.05)
    q = sc.start_configuration
    for tick in range(60):
        moving = planner.step(tick, q)
        q = q + moving.velocity * 0.05
    held = planner.hold(60, q, 'no joint state')
    assert held.mode == Mode.STALE and np.all(held.velocity == 0.0)
    resumed = planner.step(60, q)
    step_limit = sc.arm.acceleration_limit * 0.05
    assert np.all(np.abs(resumed.velocity) <= step_limit + 1e-12)
    assert resumed.scale < 1.0
