"""Joint position limits: the offline checks of every run and the online cap of the command."""

from conftest import CONFIG
from fault_tolerant_planner.core.goal_planning import plan_goal
from fault_tolerant_planner.core.methods import Method
from fault_tolerant_planner.core.online_planner import Mode, OnlinePlanner
from fault_tolerant_planner.core.safe_command import limit_scale, position_scale
from fault_tolerant_planner.core.scenario import load_scenario
from fault_tolerant_planner.core.sweep import lock_sweep
from fault_tolerant_planner.core.trajectory import check_limits, simulate
from fault_tolerant_planner.core.verification import (
    check_coefficient, check_run, has_position_limits)
import numpy as np
import pytest

LOCKED = 3          # panda_joint4


@pytest.fixture(scope='module')
def panda():
    """Return the shipped Panda scenario (URDF limits), its path and its c = 0 lock-free run."""
    scenario = load_scenario(CONFIG / 'scenario_panda.yaml')
    path = scenario.path()
    return scenario, path, simulate(scenario.arm, path, scenario.start_configuration, 0.0)


def _with_bound(arm, j: int, *, upper: float | None = None, lower: float | None = None):
    """Return ``arm`` with joint j's upper (or lower) position limit moved to the value."""
    lo, hi = arm.position_lower.copy(), arm.position_upper.copy()
    if upper is not None:
        hi[j] = upper
    if lower is not None:
        lo[j] = lower
    return arm.with_limits(lower=lo, upper=hi)


def _joint_limit(check):
    found = [v for v in check.violations if v.check == 'joint_limit']
    return found[0] if found else None


def test_the_shipped_panda_task_stays_inside_the_urdf_limits(panda):
    scenario, path, run = panda
    arm = scenario.arm
    assert has_position_limits(arm)
    assert np.all(run.q >= arm.position_lower) and np.all(run.q <= arm.position_upper)
    check = check_run(arm, path, run.qd, run.deviation, scenario.position_threshold,
                      q0=scenario.start_configuration)
    assert _joint_limit(check) is None and check_limits(arm, run).ok


def test_the_dh_arm_has_no_position_limits_and_its_checks_do_not_change(scenario_43):
    arm, path = scenario_43.arm, scenario_43.path()
    assert not has_position_limits(arm)
    run = simulate(arm, path, scenario_43.start_configuration, 5e-4)
    plain = check_run(arm, path, run.qd, run.deviation, scenario_43.position_threshold)
    with_q0 = check_run(arm, path, run.qd, run.deviation, scenario_43.position_threshold,
                        q0=scenario_43.start_configuration)
    assert plain == with_q0


def test_lock_free_run_past_an_upper_limit_says_which_joint_when_and_by_how_much(panda):
    scenario, path, run = panda
    j = 2                                         # panda_joint3 turns 0 -> 0.44 rad
    bound = 0.5 * run.q[:, j].max()
    tight = _with_bound(scenario.arm, j, upper=bound)
    check = check_run(tight, path, run.qd, run.deviation, scenario.position_threshold,
                      q0=scenario.start_configuration)
    breach = _joint_limit(check)
    assert breach is not None and not check.ok
    s = int(np.argmax(run.q[:, j]))                    # independent: the recorded angles
    assert breach.subject == 'panda_joint3' and breach.run == 'lock-free run'
    assert breach.time == pytest.approx(s * path.dt)
    assert breach.value == pytest.approx(run.q[s, j], abs=1e-12)
    assert breach.limit == bound
    excess = run.q[s, j] - bound
    assert (f'panda_joint3 angle at t = {s * path.dt:.2f} s' in breach.message
            and 'upper limit' in breach.message and f'by {excess:.3g} rad' in breach.message)
    report = check_limits(tight, run)
    assert not report.ok and report.position_exceeded.tolist() == [
        k == j for k in range(tight.n_joints)]
    assert report.max_position[j] == run.q[:, j].max()


def test_a_lower_limit_is_reported_with_its_side(panda):
    scenario, path, run = panda
    j = 1                                         # panda_joint2 rises from -0.785 rad
    bound = run.q[:, j].min() + 0.1
    check = check_run(_with_bound(scenario.arm, j, lower=bound), path, run.qd, run.deviation,
                      scenario.position_threshold, q0=scenario.start_configuration)
    breach = _joint_limit(check)
    assert breach.subject == 'panda_joint2' and breach.time == 0.0
    assert breach.value == pytest.approx(run.q[0, j]) and breach.limit == bound
    assert '< ' in breach.message and 'lower limit' in breach.message
    assert breach.ratio == pytest.approx(1 + 0.1 / (scenario.arm.position_upper[j] - bound))


def _locked_angles(scenario, path, c):
    """Return q of every run with LOCKED locked at f = 1..N, simulated one by one."""
    return np.array([simulate(scenario.arm, path, scenario.start_configuration, c,
                              locked=(LOCKED,), lock_step=f).q
                     for f in range(1, path.n_steps + 1)])


def test_locked_runs_past_a_limit_the_lock_free_run_respects_are_found(panda):
    scenario, path, run = panda
    zero = np.zeros(path.n_steps + 1)
    angles = _locked_angles(scenario, path, zero)                 # (N, N + 1, n)
    gap = angles.max(axis=(0, 1)) - run.q.max(axis=0)
    j = int(np.argmax(gap))
    assert gap[j] > 1e-3                    # a lock of joint 4 drives joint j further up
    bound = run.q[:, j].max() + 0.5 * gap[j]
    tight = _with_bound(scenario.arm, j, upper=bound)
    sweep = lock_sweep(tight, path, scenario.start_configuration, zero, (LOCKED,))
    check = check_coefficient(tight, path, scenario.start_configuration, {LOCKED: sweep},
                              scenario.position_threshold)
    breach = _joint_limit(check)
    assert breach is not None and not check.ok
    f, s = np.unravel_index(np.argmax(angles[:, :, j]), angles.shape[:2])
    assert breach.run == f'panda_joint4 locked at t_f = {(f + 1) * path.dt:.2f} s'
    assert breach.subject == tight.joint_names[j]
    assert breach.time == pytest.approx(s * path.dt)
    assert breach.value == pytest.approx(angles[f, s, j], abs=1e-9)
    # With the limit above every locked run's angle, the check passes.
    roomy = _with_bound(scenario.arm, j, upper=angles[:, :, j].max() + 1e-6)
    check = check_coefficient(roomy, path, scenario.start_configuration, {LOCKED: sweep},
                              scenario.position_threshold)
    assert _joint_limit(check) is None


def test_goal_planning_refuses_a_c_t_whose_locked_runs_leave_the_range(panda):
    scenario, _, _ = panda
    q0, goal = scenario.start_configuration, scenario.target_position
    kwargs = {'lock_candidates': LOCKED, 'duration': 6.0, 'blend': 1.5}
    plan = plan_goal(scenario.arm, q0, goal, **kwargs)
    assert plan.method == Method.DIRECT
    path = plan.path
    c = plan.c_of_t(path.times)
    free = simulate(scenario.arm, path, q0, c)
    angles = _locked_angles(scenario, path, c)
    gap = angles.max(axis=(0, 1)) - free.q.max(axis=0)
    j = int(np.argmax(gap))
    assert gap[j] > 1e-3
    tight = _with_bound(scenario.arm, j, upper=free.q[:, j].max() + 0.5 * gap[j])
    refused = plan_goal(tight, q0, goal, **kwargs)
    assert refused.method == Method.NONE
    breach = _joint_limit(refused.fit_check)
    assert refused.reason.startswith(f'c(t) not used, c = 0 instead: {breach.message}')
    assert breach.subject == tight.joint_names[j] and 'upper limit' in breach.message
    assert breach.value == pytest.approx(angles[:, :, j].max(), abs=1e-9)


# --- online ---------------------------------------------------------------------------------

NAMES = tuple(f'j{i}' for i in range(7))


def test_position_scale_stops_exactly_at_the_limit_next_to_it():
    lower, upper = np.full(7, -1.0), np.full(7, 1.0)
    q = np.array([0.0, 0.999, 0.2, -0.3, 0.0, 0.5, -0.9995])
    velocity = np.array([0.1, 0.4, -0.2, 0.05, 0.0, 0.1, -0.02])
    dt = 0.05
    s, why = position_scale(velocity, q, lower, upper, dt, NAMES)
    assert s == pytest.approx(0.001 / (0.4 * dt))         # joint 1 binds: 0.001 rad of room
    assert why == 'j1 0.001 rad from its upper limit 1 rad'
    nxt = q + s * velocity * dt
    assert nxt[1] == pytest.approx(1.0, abs=1e-15)
    assert np.all(nxt <= upper + 1e-15) and np.all(nxt >= lower - 1e-15)


def test_a_joint_at_its_limit_commanded_outwards_forces_zero_and_inwards_passes():
    lower, upper = np.full(7, -1.0), np.full(7, 1.0)
    q = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.2])     # j2 at its lower limit, j6 past
    out = np.array([0.1, 0.0, -0.01, 0.0, 0.0, 0.0, 0.0])
    assert position_scale(out, q, lower, upper, 0.05, NAMES) == (
        0.0, 'j2 at its lower limit -1 rad, commanded outwards')
    back = np.array([0.1, 0.0, 0.01, 0.0, 0.0, 0.0, -0.3])
    assert position_scale(back, q, lower, upper, 0.05, NAMES) == (1.0, '')
    # The cap is hard: limit_scale never goes above it, even to meet the step limit.
    assert limit_scale(out, np.full(7, 0.5), np.ones(7), np.full(7, 0.1), cap=0.0) == 0.0


@pytest.mark.parametrize('seed', range(6))
def test_position_scale_is_the_largest_safe_scale(seed):
    rng = np.random.default_rng(seed)
    lower, upper = -rng.uniform(0.5, 2.0, 7), rng.uniform(0.5, 2.0, 7)
    q = rng.uniform(lower, upper)
    velocity, dt = rng.normal(0, 2.0, 7), 0.05
    s, _ = position_scale(velocity, q, lower, upper, dt, NAMES)
    grid = np.linspace(0.0, 1.0, 100001)                    # independent: brute force
    inside = np.all((q + grid[:, None] * velocity * dt <= upper)
                    & (q + grid[:, None] * velocity * dt >= lower), axis=1)
    best = grid[np.argmin(inside)] if not inside.all() else 1.0
    assert s == pytest.approx(best, abs=2e-5)
    assert np.all(q + s * velocity * dt <= upper + 1e-12)
    assert np.all(q + s * velocity * dt >= lower - 1e-12)


def test_the_planner_keeps_the_direction_and_stops_a_joint_at_its_limit(panda):
    scenario, path, run = panda
    tick = 40
    q = run.q[tick]
    free = OnlinePlanner(scenario.arm, path, lambda t: 0.0, period_s=path.dt).step(tick, q)
    j = int(np.argmax(free.velocity))                    # the joint moving up fastest
    assert free.scale == 1.0 and free.velocity[j] > 0
    room = 0.3 * free.velocity[j] * path.dt
    arm = _with_bound(scenario.arm, j, upper=q[j] + room)
    near = OnlinePlanner(arm, path, lambda t: 0.0, period_s=path.dt).step(tick, q)
    assert near.scale == pytest.approx(0.3)
    np.testing.assert_allclose(near.velocity, 0.3 * free.velocity, rtol=1e-12)
    assert near.position[j] == pytest.approx(q[j] + room, abs=1e-15)
    assert near.mode == Mode.TRACKING and arm.joint_names[j] in near.reason
    at = OnlinePlanner(_with_bound(scenario.arm, j, upper=q[j]), path, lambda t: 0.0,
                       period_s=path.dt).step(tick, q)
    assert at.scale == 0.0 and not at.velocity.any() and at.mode == Mode.TRACKING
    assert f'{arm.joint_names[j]} at its upper limit' in at.reason


def test_closed_loop_positions_never_pass_a_tight_limit(panda):
    scenario, path, run = panda
    j = 2
    bound = 0.5 * run.q[:, j].max()
    arm = _with_bound(scenario.arm, j, upper=bound)
    planner = OnlinePlanner(arm, path, lambda t: 0.0, period_s=path.dt)
    q, scaled = scenario.start_configuration.copy(), 0
    for tick in range(path.n_steps + 1):
        command = planner.step(tick, q)
        q = command.position
        scaled += command.scale < 1.0
        assert np.all(q <= arm.position_upper + 1e-12), tick
        assert np.all(q >= arm.position_lower - 1e-12), tick
    assert scaled > 0 and q[j] == pytest.approx(bound, abs=1e-9)
