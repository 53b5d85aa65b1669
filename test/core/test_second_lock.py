"""A second lock in the online planner: the Jacobian without both columns, its jump reported."""

from fault_tolerant_planner.core.goal_planning import plan_goal
from fault_tolerant_planner.core.joint_lock import healthy_mask
from fault_tolerant_planner.core.kinematics import forward_kinematics, position_jacobian
from fault_tolerant_planner.core.online_planner import Mode, OnlinePlanner
from fault_tolerant_planner.core.resolved_rate import rate_terms
from fault_tolerant_planner.core.sweep import lock_sweep
import numpy as np

JOINT_2, JOINT_6 = 1, 5
FIRST, SECOND = 60, 150


def test_second_lock_switches_to_the_jacobian_without_both_columns(scenario_43):
    sc = scenario_43
    plan = plan_goal(sc.arm, sc.start_configuration, sc.target_position,
                     lock_candidates=JOINT_2, duration=sc.duration, blend=sc.blend_time)
    assert plan.success and plan.method == 'direct'
    path = plan.path
    planner = OnlinePlanner(sc.arm, path, plan.c_of_t, period_s=path.dt)
    q = sc.start_configuration.copy()
    previous = np.zeros(7)
    frozen = {}
    jumps = {}
    for tick in range(path.n_steps + 1):
        if tick == FIRST:
            assert planner.set_locked({JOINT_2})
            frozen[JOINT_2] = q[JOINT_2]
        if tick == SECOND:
            assert planner.set_locked({JOINT_2, JOINT_6})
            frozen[JOINT_6] = q[JOINT_6]
        command = planner.step(tick, q)
        if tick in (FIRST, SECOND):
            assert command.jump is not None
            np.testing.assert_allclose(command.jump, command.velocity - previous, atol=1e-15)
            jumps[tick] = command.jump
        else:
            assert command.jump is None
        if SECOND <= tick < path.n_steps:
            assert command.mode == Mode.REDUCED and command.locked == (JOINT_2, JOINT_6)
            assert command.velocity[JOINT_2] == 0.0 and command.velocity[JOINT_6] == 0.0
            assert command.scale == 1.0
            # The law on the Jacobian without columns 2 and 6 (eq. 2, 29), computed apart:
            _, xd = path.at(tick * path.dt)
            mask = healthy_mask(7, (JOINT_2, JOINT_6))
            expected = rate_terms(sc.arm, q, xd, mask).command(plan.c_of_t(tick * path.dt))
            np.testing.assert_allclose(command.velocity, expected, atol=1e-15)
            jacobian = position_jacobian(sc.arm, q)[:, mask]
            np.testing.assert_allclose(jacobian @ command.velocity[mask], xd, atol=1e-12)
        previous = command.velocity
        q = q + command.velocity * path.dt
    for k, angle in frozen.items():
        assert q[k] == angle
    deviation = np.abs(forward_kinematics(sc.arm, q) - sc.target_position)
    assert np.all(deviation <= sc.position_threshold)
    # The first jump is the one precompute's sweep predicts for joint_2 at that step.
    sweep = lock_sweep(sc.arm, path, sc.start_configuration, plan.c_of_t(path.times),
                       (JOINT_2,))
    np.testing.assert_allclose(jumps[FIRST], sweep.jump[FIRST - 1], atol=1e-13)
    assert np.linalg.norm(jumps[SECOND]) > 0.0


def test_second_lock_jump_is_the_reduced_arm_plan_s_prediction(scenario_43):
    # After joint_2 locks, a goal planned on the reduced arm for a lock of joint_6; the
    # planner's second-lock jump at every tried step is the plan's sweep at that step.
    sc = scenario_43
    plan = plan_goal(sc.arm, sc.start_configuration, [9.0, 1.0, 3.0], locked={JOINT_2},
                     lock_candidates=JOINT_6, duration=12.0, blend=2.0)
    assert plan.success and plan.method == 'direct', plan.reason
    sweep = lock_sweep(plan.arm.arm, plan.path, plan.start,
                       plan.c_of_t(plan.path.times), (plan.arm.index(JOINT_6),))
    for f in (40, 200):
        planner = OnlinePlanner(sc.arm, plan.path, plan.c_of_t, period_s=0.05)
        planner.set_locked({JOINT_2})
        q = sc.start_configuration.copy()
        for tick in range(f + 1):
            if tick == f:
                planner.set_locked({JOINT_2, JOINT_6})
            command = planner.step(tick, q)
            q = q + command.velocity * 0.05
        np.testing.assert_allclose(command.jump[list(plan.arm.healthy)], sweep.jump[f - 1],
                                   atol=1e-12)
        assert command.jump[JOINT_2] == 0.0
