"""The task sequence without ROS: goals planned, executed, preempted, refused."""

import threading
import time

from fault_tolerant_planner.core import rate_kernel
from fault_tolerant_planner.core.goal_planning import plan_goal
from fault_tolerant_planner.core.kinematics import forward_kinematics
from fault_tolerant_planner.core.online_planner import Mode, OnlinePlanner
from fault_tolerant_planner.core.task_sequence import (
    GoalRequest, PlanWorker, rest_ramp, STOPPING_MODE, TaskSequencer, TaskState)
import numpy as np
import pytest

GOAL = np.array([[9.0, 1.0, 3.0]])


class InlineWorker:
    """Run each job at once, in the caller's thread (a deterministic :class:`PlanWorker`)."""

    def __init__(self, plan):
        self.plan, self.done, self.jobs = plan, None, []

    def submit(self, job_id, *args):
        self.jobs.append(args)
        self.done = (job_id, self.plan(*args))

    def result(self):
        done, self.done = self.done, None
        return done

    def close(self):
        pass


@pytest.fixture(scope='module')
def warm():
    """Compile the kernels once."""
    rate_kernel.warm_up()


def sequencer_of(scenario, **plan_options):
    arm, dt = scenario.arm, scenario.control_interval

    def plan(q, points, locked):
        return plan_goal(arm, q, points, locked=locked, lock_candidates=plan_options.get(
            'candidates', scenario.lock_index), dt=dt, threshold=scenario.position_threshold,
            max_tip_speed=0.3, max_tip_accel=0.15)

    def make_planner(path, c_of_t):
        return OnlinePlanner(arm, path, c_of_t, period_s=dt, feedback_gain=5.0)
    worker = InlineWorker(plan)
    return TaskSequencer(arm, period_s=dt, plan=plan, make_planner=make_planner,
                         worker=worker), worker


def run(sequencer, q, ticks, until=None):
    """Integrate the commands as a perfect arm would; return (q, commands)."""
    commands = []
    for _ in range(ticks):
        command = sequencer.step(q)
        commands.append(command)
        if command is not None:
            q = q + command.velocity * sequencer.period_s
        if until is not None and until(sequencer):
            break
    return q, commands


def test_rest_ramp_stays_within_the_acceleration_limits_and_ends_at_rest():
    velocity = np.array([0.09, -0.05, 0.0, 0.02, -0.1, 0.001, 0.03])
    limit = np.array([0.5, 0.5, 0.5, 0.2, 0.5, 0.5, 0.5])
    ramp = rest_ramp(velocity, limit, 0.05)
    steps = np.diff(np.vstack([velocity, ramp]), axis=0)
    assert np.all(np.abs(steps) <= limit * 0.05 + 1e-15)
    assert np.all(ramp[-1] == 0.0) and np.any(ramp[-2] != 0.0)
    # Fewest ticks: joint 5 (0.1 rad/s at 0.025 rad/s per tick) needs 4.
    assert len(ramp) == int(np.ceil(np.max(np.abs(velocity) / (limit * 0.05))))
    for v in ramp:       # the direction is kept
        np.testing.assert_allclose(np.cross(v[:3], velocity[:3]), 0.0, atol=1e-15)
    assert rest_ramp(np.zeros(7), limit, 0.05) == []


def test_worker_plans_the_newest_job_in_its_thread():
    started, release = threading.Event(), threading.Event()
    threads = []

    def plan(value):
        threads.append((threading.current_thread().name, value))
        started.set()
        release.wait(5.0)
        return value * 10
    worker = PlanWorker(plan)
    worker.submit(1, 1)
    assert started.wait(5.0)
    worker.submit(2, 2)          # waits: replaced by 3 before it starts
    worker.submit(3, 3)
    release.set()
    done = None
    deadline = time.monotonic() + 5.0
    while (done is None or done[0] != 3) and time.monotonic() < deadline:
        done = worker.result() or done
        time.sleep(0.001)
    worker.close()
    assert done == (3, 30)
    assert threads == [('goal-planning', 1), ('goal-planning', 3)]     # 2 never planned
    assert worker.result() is None


def test_goal_after_the_task_is_planned_reached_and_reported(scenario_43, warm):
    sequencer, worker = sequencer_of(scenario_43)
    q = scenario_43.start_configuration
    assert sequencer.step(q) is None and sequencer.state == TaskState.IDLE
    assert sequencer.submit(GoalRequest(GOAL), q)
    assert sequencer.step(q).mode == Mode.TRACKING       # planned (inline), followed at once
    assert sequencer.state == TaskState.MOVING and 'c(t) direct' in sequencer.reason
    q, commands = run(sequencer, q, 400, until=lambda s: s.state == TaskState.DONE)
    assert sequencer.state == TaskState.DONE, sequencer.reason
    plan = sequencer.plan
    assert plan.success and plan.method == 'direct' and plan.expected_reduction > 0.5
    assert 'ended' in sequencer.reason and 0.0 < sequencer.latency_s < 5.0
    reached = forward_kinematics(scenario_43.arm, q)
    assert np.all(np.abs(reached - GOAL[0]) <= scenario_43.position_threshold)
    # The task's commands follow the plan's time axis from tick 0.
    moving = [c for c in commands if c.mode == Mode.TRACKING]
    assert moving[0].time == 0.05 and len(moving) == plan.path.n_steps - 1


def test_a_goal_during_a_task_stops_it_within_the_limits_then_plans(scenario_43, warm):
    sequencer, worker = sequencer_of(scenario_43)
    arm, dt = scenario_43.arm, scenario_43.control_interval
    q = scenario_43.start_configuration
    sequencer.start(OnlinePlanner(arm, scenario_43.path(), lambda t: 0.0, period_s=dt),
                    scenario_43.name)
    q, before = run(sequencer, q, 100)
    assert sequencer.state == TaskState.MOVING
    assert sequencer.submit(GoalRequest(GOAL), q) and sequencer.state == TaskState.STOPPING
    q, ramp = run(sequencer, q, 50, until=lambda s: s.state != TaskState.STOPPING)
    stopping = [c for c in ramp if c.mode == STOPPING_MODE]
    assert stopping and np.all(stopping[-1].velocity == 0.0)
    velocities = np.vstack([before[-1].velocity] + [c.velocity for c in stopping])
    assert np.all(np.abs(np.diff(velocities, axis=0)) <= arm.acceleration_limit * dt + 1e-12)
    # Planned from the configuration at rest, then followed.
    assert sequencer.state == TaskState.PLANNING
    q, _ = run(sequencer, q, 1)
    assert sequencer.state == TaskState.MOVING
    np.testing.assert_allclose(worker.jobs[-1][0], q)
    np.testing.assert_allclose(sequencer.plan.path.start, forward_kinematics(arm, q))


def test_unreachable_goal_is_rejected_and_the_arm_held(scenario_43, warm):
    sequencer, _ = sequencer_of(scenario_43)
    q = scenario_43.start_configuration
    sequencer.submit(GoalRequest(np.array([[30.0, 1.0, 3.0]])), q)
    _, commands = run(sequencer, q, 3)
    assert sequencer.state == TaskState.REJECTED and 'reach' in sequencer.reason
    assert all(np.all(c.velocity == 0.0) for c in commands)


def test_lock_while_planning_replans_on_the_reduced_arm(scenario_43, warm):
    plans = []

    def plan(q, points, locked):
        plans.append(locked)
        return plan_goal(scenario_43.arm, q, points, locked=locked, lock_candidates=5,
                         max_tip_speed=0.3, max_tip_accel=0.15)
    dt = scenario_43.control_interval
    gate = threading.Event()
    worker = PlanWorker(lambda *a: (gate.wait(5.0), plan(*a))[1])
    sequencer = TaskSequencer(
        scenario_43.arm, period_s=dt, plan=plan, worker=worker,
        make_planner=lambda path, c: OnlinePlanner(scenario_43.arm, path, c, period_s=dt))
    q = scenario_43.start_configuration
    sequencer.submit(GoalRequest(GOAL), q)
    assert sequencer.set_locked((1,), q)
    gate.set()
    deadline = time.monotonic() + 10.0
    while sequencer.state == TaskState.PLANNING and time.monotonic() < deadline:
        command = sequencer.step(q)
        assert np.all(command.velocity == 0.0)
        time.sleep(0.01)
    worker.close()
    assert sequencer.state == TaskState.MOVING, sequencer.reason
    assert sequencer.plan.locked == (1,) and sequencer.plan.candidates == (5,)
    assert sequencer.planner.locked == (1,) and plans[-1] == (1,)
    command = sequencer.step(q)
    assert command.mode == Mode.REDUCED and command.velocity[1] == 0.0
    assert command.jump is None             # started at rest on the reduced arm


def test_fewer_than_three_healthy_joints_stop_the_task_and_refuse_goals(scenario_43, warm):
    sequencer, worker = sequencer_of(scenario_43)
    arm, dt = scenario_43.arm, scenario_43.control_interval
    q = scenario_43.start_configuration
    sequencer.start(OnlinePlanner(arm, scenario_43.path(), lambda t: 0.0, period_s=dt),
                    scenario_43.name)
    q, _ = run(sequencer, q, 20)
    sequencer.set_locked((0, 1, 2, 3, 4), q)
    q, commands = run(sequencer, q, 3)
    assert sequencer.state == TaskState.STOPPED
    assert all(np.all(c.velocity == 0.0) for c in commands)
    assert not sequencer.submit(GoalRequest(GOAL), q)
    assert sequencer.state == TaskState.REJECTED and '2 healthy joints' in sequencer.reason
    assert worker.jobs == []


def test_a_bad_goal_message_rejects_only_at_rest(scenario_43, warm):
    sequencer, _ = sequencer_of(scenario_43)
    arm, dt = scenario_43.arm, scenario_43.control_interval
    assert sequencer.reject('goal rejected: frame') and sequencer.state == TaskState.REJECTED
    sequencer.start(OnlinePlanner(arm, scenario_43.path(), lambda t: 0.0, period_s=dt),
                    scenario_43.name)
    assert not sequencer.reject('goal rejected: frame') and sequencer.active
    assert sequencer.state == TaskState.MOVING
