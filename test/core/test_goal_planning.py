"""Goals planned at run time: path, c(t) for an unexpected lock, verification, rejections."""

from fault_tolerant_planner.core.direct_fit import fit_direct
from fault_tolerant_planner.core.goal_planning import MIN_GAIN, plan_goal
from fault_tolerant_planner.core.joint_lock import healthy_mask
from fault_tolerant_planner.core.kinematics import forward_kinematics, position_jacobian
from fault_tolerant_planner.core.online_planner import OnlinePlanner
from fault_tolerant_planner.core.rate_kernel import warm_up
from fault_tolerant_planner.core.reduced_arm import reduced_arm
from fault_tolerant_planner.core.resolved_rate import rate_terms
from fault_tolerant_planner.core.sweep import free_run, lock_sweep, sweep_of_run
from fault_tolerant_planner.core.trajectory import simulate
from fault_tolerant_planner.core.verification import check_coefficient, check_run
from fault_tolerant_planner.core.waypoint_path import goal_path, segment_timing, WaypointPath
from fault_tolerant_planner.tools import pipeline
import numpy as np
import pytest

JOINT_2, JOINT_3, JOINT_6 = 1, 2, 5


@pytest.fixture(scope='module', autouse=True)
def compiled():
    """Compile (or load) the kernels once, so no test times the compiler."""
    warm_up()


@pytest.fixture(scope='module')
def plan_43(scenario_43):
    """Plan the 4.3 task as a goal: its target, T = 12 s, t_a = 2 s, c(t) for joint_2."""
    sc = scenario_43
    return plan_goal(sc.arm, sc.start_configuration, sc.target_position,
                     lock_candidates=JOINT_2, duration=sc.duration, blend=sc.blend_time,
                     threshold=sc.position_threshold)


def test_sweep_of_a_given_run_is_the_lock_sweep(scenario_43, plan_43):
    sc, path = scenario_43, plan_43.path
    c = plan_43.c_of_t(path.times)
    fast = sweep_of_run(sc.arm, path, free_run(sc.arm, path, sc.start_configuration, c),
                        (JOINT_2,))
    slow = lock_sweep(sc.arm, path, sc.start_configuration, c, (JOINT_2,))
    for name in ('jump', 'max_deviation', 'max_speed', 'max_step', 'healthy_qd',
                 'healthy_deviation'):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)
    assert np.array_equal(fast.singular, slow.singular)


def test_goal_accepted_verified_as_precompute_and_close_to_fit_direct(scenario_43, plan_43):
    sc, plan = scenario_43, plan_43
    assert plan.success and plan.method == 'direct' and plan.reason == ''
    np.testing.assert_array_equal(plan.path.position, sc.path().position)
    assert plan.candidates == (JOINT_2,) and plan.check.ok
    # The verification on the numpy sweeps of the same c(t), as precompute checks it.
    path, q0 = sc.path(), sc.start_configuration
    zero = lock_sweep(sc.arm, path, q0, np.zeros(path.n_steps + 1), (JOINT_2,))
    made = lock_sweep(sc.arm, path, q0, plan.c_of_t(path.times), (JOINT_2,))
    slow_check = check_coefficient(sc.arm, path, q0, {JOINT_2: made}, sc.position_threshold,
                                   uncompensated={JOINT_2: zero})
    assert slow_check.ok and slow_check.reason == plan.check.reason
    reduction = 1 - made.average_jump / zero.average_jump
    assert plan.expected_reduction == pytest.approx(reduction, abs=1e-9)
    # The slow path (precompute's fit) reaches 90.0 %: the fast fit within 0.2 points,
    # never worse by more than 0.05 (it minimises the exact objective, not a fixed point).
    direct = fit_direct(sc.arm, path, q0, [JOINT_2], threshold=sc.position_threshold)
    slow_reduction = 1 - direct.sweeps[JOINT_2].average_jump / zero.average_jump
    assert direct.success
    assert abs(plan.expected_reduction - slow_reduction) < 2e-3
    assert plan.expected_reduction > slow_reduction - 5e-4
    assert plan.expected_reduction > MIN_GAIN == pipeline.MIN_GAIN
    assert plan.planning_time < 2.0


def test_failed_c_of_t_falls_back_to_c0_with_precompute_s_reason(scenario_43):
    sc = scenario_43
    plan = plan_goal(sc.arm, sc.start_configuration, sc.target_position,
                     lock_candidates=JOINT_3, duration=sc.duration, blend=sc.blend_time)
    assert plan.success and plan.method == 'none'
    assert np.all(plan.c_of_t(plan.path.times) == 0.0)
    path, q0 = plan.path, sc.start_configuration
    fitted = plan.fit.function(path.times)
    slow = check_coefficient(sc.arm, path, q0,
                             {JOINT_3: lock_sweep(sc.arm, path, q0, fitted, (JOINT_3,))},
                             sc.position_threshold, uncompensated={JOINT_3: lock_sweep(
                                 sc.arm, path, q0, np.zeros(path.n_steps + 1), (JOINT_3,))})
    assert not slow.ok and plan.fit_check.reason == slow.reason
    assert plan.reason.startswith(f'c(t) not used, c = 0 instead: {slow.reason}')
    assert 'with c = 0 a lock breaks a limit as well: joint_3 locked' in plan.reason


def test_goal_out_of_reach_is_rejected(scenario_43):
    sc = scenario_43
    target = np.array([12.0, 5.0, 0.0])
    plan = plan_goal(sc.arm, sc.start_configuration, target, lock_candidates=JOINT_2,
                     duration=12.0, blend=2.0)
    distance = np.hypot(12.0, 5.0)       # 13 m, beyond the 12.75 m of sum sqrt(a^2 + d^2)
    reach = sum(np.hypot(a, d) for a, d in zip(sc.arm.a, sc.arm.d))
    assert not plan.success and plan.path is None
    assert plan.reason == (f'target (12, 5, 0) m is {distance:.4g} m from the base, beyond '
                           f"the arm's reach of {reach:.4g} m")


def test_goal_whose_c0_run_breaks_a_limit_is_rejected(scenario_43):
    sc = scenario_43
    plan = plan_goal(sc.arm, sc.start_configuration, sc.target_position,
                     lock_candidates=JOINT_2, duration=2.0, blend=0.5)
    path = goal_path(forward_kinematics(sc.arm, sc.start_configuration), sc.target_position,
                     dt=0.05, duration=2.0, blend=0.5)
    run = simulate(sc.arm, path, sc.start_configuration, 0.0)
    summary = check_run(sc.arm, path, run.qd, run.deviation, sc.position_threshold).summary
    assert not plan.success and plan.method == 'none'
    assert plan.reason == f'with c = 0 the task already breaks a limit: {summary}'
    assert 'joint_4 speed at t = 1.50 s: 0.437 rad/s > 0.1 rad/s limit' in plan.reason


def test_goal_singular_on_the_way_is_rejected(scenario_43):
    sc = scenario_43
    target = np.array([12.6, 0.0, 0.5])          # nearly stretched out
    plan = plan_goal(sc.arm, sc.start_configuration, target, lock_candidates=JOINT_2,
                     duration=12.0, blend=2.0)
    run = simulate(sc.arm, plan.path, sc.start_configuration, 0.0)
    sigma = np.linalg.svd(position_jacobian(sc.arm, run.q), compute_uv=False)[:, -1]
    s = int(np.argmin(sigma))
    assert sigma[s] < 0.1
    assert not plan.success
    assert plan.reason == (f'singular on the way: sigma_min {sigma[s]:.3g} m/rad < 0.1 m/rad '
                           f'at t = {s * 0.05:.2f} s (lock-free run, c = 0; the planner would '
                           'damp there)')


def test_fewer_than_three_healthy_joints_refused(scenario_43):
    sc = scenario_43
    plan = plan_goal(sc.arm, sc.start_configuration, [9.0, 1.0, 3.0],
                     locked={1, 2, 3, 4, 5}, lock_candidates='all', duration=12.0, blend=2.0)
    assert not plan.success and plan.path is None
    assert plan.reason == ('2 healthy joints left (joint_1, joint_7): a 3-D position needs '
                           'at least 3')


def test_waypoint_path_follows_segments_at_rest_at_each_corner(scenario_43):
    sc = scenario_43
    start = forward_kinematics(sc.arm, sc.start_configuration)
    points = np.array([[9.0, 2.0, 3.8], [9.3, 1.0, 3.3]])
    path = goal_path(start, points, dt=0.05, max_tip_speed=0.1, max_tip_accel=0.05)
    assert isinstance(path, WaypointPath)
    lengths = np.linalg.norm(np.diff(np.vstack([start, points]), axis=0), axis=1)
    for i, length in enumerate(lengths):
        shortest, blend = segment_timing(length, 0.1, 0.05)
        span = path.segment_times[i + 1] - path.segment_times[i]
        assert shortest <= span < shortest + 0.05 and path.segment_blends[i] == blend
        corner = int(round(path.segment_times[i + 1] / 0.05))
        np.testing.assert_allclose(path.position[corner], points[i], atol=1e-12)
        assert np.all(path.velocity[corner] == 0.0)
    for s in (0, 37, 100, path.n_steps):          # at() agrees with the samples
        x, xd = path.at(path.times[s])
        np.testing.assert_allclose(x, path.position[s], atol=1e-12)
        np.testing.assert_allclose(xd, path.velocity[s], atol=1e-12)
    # Speed and acceleration within the tip limits (finite differences of the samples).
    speed = np.linalg.norm(path.velocity, axis=1)
    assert speed.max() <= 0.1 + 1e-12
    accel = np.linalg.norm(np.diff(path.velocity, axis=0), axis=1) / 0.05
    assert accel.max() <= 0.05 + 1e-9
    np.testing.assert_allclose(np.diff(path.position, axis=0) / 0.05,
                               0.5 * (path.velocity[1:] + path.velocity[:-1]), atol=2e-4)


def test_waypoint_goal_is_planned_and_followed(scenario_43):
    sc = scenario_43
    points = np.array([[9.0, 2.0, 3.8], [9.3, 1.0, 3.3]])
    plan = plan_goal(sc.arm, sc.start_configuration, points, lock_candidates=JOINT_2,
                     max_tip_speed=0.1, max_tip_accel=0.05, threshold=sc.position_threshold)
    assert plan.success and isinstance(plan.path, WaypointPath), plan.reason
    assert plan.method in ('direct', 'none') and plan.check is not None
    planner = OnlinePlanner(sc.arm, plan.path, plan.c_of_t, period_s=0.05)
    q = sc.start_configuration.copy()
    for tick in range(plan.path.n_steps + 1):
        q = q + planner.step(tick, q).velocity * 0.05
    assert np.all(np.abs(forward_kinematics(sc.arm, q) - points[-1]) <= 0.01)


def test_reduced_arm_is_the_full_arm_with_the_columns_removed(scenario_43, configurations):
    arm = scenario_43.arm
    for locked in [(1,), (1, 5), (0, 6)]:
        reduced = reduced_arm(arm, configurations[0], locked)
        for q in configurations[1:6]:
            full = reduced.expand(reduced.reduce(q))
            xd = np.array([0.02, -0.01, 0.03])
            mine = rate_terms(reduced.arm, reduced.reduce(q), xd, np.ones(7 - len(locked), bool))
            theirs = rate_terms(arm, full, xd, healthy_mask(7, locked))
            np.testing.assert_allclose(mine.position, forward_kinematics(arm, full), atol=1e-12)
            keep = list(reduced.healthy)
            np.testing.assert_allclose(position_jacobian(reduced.arm, reduced.reduce(q)),
                                       position_jacobian(arm, full)[:, keep], atol=1e-12)
            np.testing.assert_allclose(mine.task, theirs.task[keep], atol=1e-12)
            np.testing.assert_allclose(mine.null, theirs.null[keep], rtol=1e-9, atol=1e-9)


def test_plan_on_reduced_arm_covers_a_further_lock(scenario_43):
    sc = scenario_43
    q = sc.start_configuration
    plan = plan_goal(sc.arm, q, [9.0, 1.0, 3.0], locked={JOINT_2}, lock_candidates=JOINT_6,
                     duration=12.0, blend=2.0)
    assert plan.success and plan.method == 'direct', plan.reason
    assert plan.locked == (JOINT_2,) and plan.candidates == (JOINT_6,)
    assert plan.arm.arm.n_joints == 6 and plan.expected_reduction > 0.5
    # The full arm's planner, joint_2 locked from the start, joint_6 locking at tick 130:
    # the jump it measures is the one the plan's sweep predicts for that lock step.
    f = 130
    predicted = {}
    for c_name, coefficient in (('c(t)', plan.c_of_t), ('c = 0', lambda t: 0.0)):
        planner = OnlinePlanner(sc.arm, plan.path, coefficient, period_s=0.05)
        planner.set_locked({JOINT_2})
        state = q.copy()
        for tick in range(plan.path.n_steps + 1):
            if tick == f:
                planner.set_locked({JOINT_2, JOINT_6})
            command = planner.step(tick, state)
            if tick == f:
                predicted[c_name] = command.jump
            assert command.velocity[JOINT_2] == 0.0
            state = state + command.velocity * 0.05
        np.testing.assert_allclose(state[JOINT_2], q[JOINT_2])
    reduced, j6 = plan.arm, plan.arm.index(JOINT_6)
    table = plan.c_of_t(plan.path.times)
    for c_name, c in (('c(t)', table), ('c = 0', np.zeros_like(table))):
        sweep = lock_sweep(reduced.arm, plan.path, plan.start, c, (j6,))
        np.testing.assert_allclose(predicted[c_name][list(reduced.healthy)],
                                   sweep.jump[f - 1], atol=1e-12)
    assert np.linalg.norm(predicted['c(t)']) < np.linalg.norm(predicted['c = 0'])


def test_three_healthy_joints_plan_without_compensation(scenario_43):
    sc = scenario_43
    plan = plan_goal(sc.arm, sc.start_configuration, [9.0, 1.0, 3.0],
                     locked={1, 4, 5, 6}, lock_candidates='all', duration=12.0, blend=2.0)
    assert plan.success and plan.method == 'none' and plan.candidates == ()
    assert plan.reason == ('a further lock would leave 2 healthy joints: the planner stops '
                           'then, and with no redundancy now c(t) changes nothing')
    named = plan_goal(sc.arm, sc.start_configuration, [9.0, 1.0, 3.0], locked={1, 4, 5, 6},
                      lock_candidates=[1, 2], duration=12.0, blend=2.0)
    assert named.reason.startswith('joint_2 is locked already; a further lock would leave')


def test_goals_use_the_kernels_warm_up_compiled(scenario_43):
    # A goal after warm_up compiles nothing more: one signature per kernel, whatever the
    # arm (DH, or the reduced arm's URDF form), path or read-only inputs.
    from fault_tolerant_planner.core import rate_kernel
    sc = scenario_43
    q = sc.start_configuration.copy()
    q.flags.writeable = False
    plan = plan_goal(sc.arm, q, np.array([[9.0, 2.0, 3.8], [9.3, 1.0, 3.3]]), locked={1},
                     lock_candidates=5, max_tip_speed=0.1, max_tip_accel=0.05)
    assert plan.path is not None and plan.fit is not None
    for kernel in (rate_kernel._rate_terms, rate_kernel._healthy_runs,
                   rate_kernel._locked_runs):
        assert len(kernel.signatures) == 1, kernel


def test_all_candidates_leave_out_what_precompute_leaves_out(scenario_43):
    sc = scenario_43
    plan = plan_goal(sc.arm, sc.start_configuration, sc.target_position,
                     lock_candidates='all', duration=sc.duration, blend=sc.blend_time)
    good, bad, _ = pipeline.recoverable_joints(sc)
    assert plan.candidates == tuple(good)
    assert plan.left_out == {sc.arm.joint_names[k]: reason for k, reason in bad.items()}
    # One c(t) for joints wanting opposite signs helps none enough (as precompute --joint
    # any finds): the plan keeps c = 0 and says which joint would lose.
    assert plan.success and plan.method == 'none' and plan.expected_reduction == 0.0
    assert plan.reason.startswith('c(t) not used, c = 0 instead: no gain')
    assert plan.mean_jump == plan.mean_jump_zero


def test_goal_without_motion_or_with_a_bad_duration_is_rejected_naming_it(scenario_43):
    sc = scenario_43
    here = forward_kinematics(sc.arm, sc.start_configuration)
    still = plan_goal(sc.arm, sc.start_configuration, here, duration=12.0, blend=2.0)
    assert not still.success
    assert still.reason == 'waypoints: every point is the current tip position: no motion'
    odd = plan_goal(sc.arm, sc.start_configuration, sc.target_position, duration=12.01,
                    blend=2.0)
    assert not odd.success
    assert odd.reason == 'duration: 12.01 s is not a whole number of 0.05 s intervals'
    untimed = plan_goal(sc.arm, sc.start_configuration, sc.target_position)
    assert not untimed.success and untimed.reason.startswith(
        'max_tip_speed: give max_tip_speed and max_tip_accel')


def test_urdf_arm_kernels_and_reduced_arm_agree_with_numpy():
    # The Panda from its URDF: joints about z_i of frame i, a tool offset after the last one.
    from conftest import CONFIG
    from fault_tolerant_planner.core.arm_file import load_arm_model
    arm = load_arm_model(CONFIG / 'panda_arm.yaml')
    q = np.deg2rad([0.0, -45.0, 0.0, -135.0, 0.0, 90.0, 45.0])
    start = forward_kinematics(arm, q)
    path = goal_path(start, start + [0.1, 0.05, -0.05], dt=0.05, duration=6.0, blend=1.0)
    c = np.full(path.n_steps + 1, 0.5)
    fast = sweep_of_run(arm, path, free_run(arm, path, q, c), (2,))
    slow = lock_sweep(arm, path, q, c, (2,))
    np.testing.assert_allclose(fast.jump, slow.jump, atol=1e-13)
    np.testing.assert_allclose(fast.max_speed, slow.max_speed, atol=1e-13)
    np.testing.assert_allclose(fast.max_deviation, slow.max_deviation, atol=1e-13)
    for locked in [(1,), (0, 6)]:
        reduced = reduced_arm(arm, q, locked)
        angles = reduced.reduce(q) + 0.2
        xd = np.array([0.01, 0.02, -0.01])
        mine = rate_terms(reduced.arm, angles, xd, np.ones(reduced.arm.n_joints, bool))
        theirs = rate_terms(arm, reduced.expand(angles), xd, healthy_mask(7, locked))
        keep = list(reduced.healthy)
        np.testing.assert_allclose(mine.position, theirs.position, atol=1e-13)
        np.testing.assert_allclose(mine.task, theirs.task[keep], atol=1e-12)
        np.testing.assert_allclose(mine.null, theirs.null[keep], atol=1e-12)
