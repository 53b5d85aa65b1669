"""Failure behaviour on a real ROS graph: bad messages, stale streams, killed nodes."""

import os
import signal
import subprocess
import sys
import time

from conftest import CONFIG, ros_child_env, unique_domain_id
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fault_tolerant_planner.core.kinematics import position_jacobian
from fault_tolerant_planner.core.online_planner import Mode, OnlinePlanner
from fault_tolerant_planner.nodes.planner_node import PlannerNode
from fault_tolerant_planner.nodes.qos import STREAM
from fault_tolerant_planner.nodes.sim_arm_node import SimArmNode
from graph_support import joint_state_msg, NAMES, overrides
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from ros_fixtures import wait_until
from sensor_msgs.msg import JointState

SCENARIO = str(CONFIG / 'scenario_4_3.yaml')
# Nodes in this process or as child processes (all but one test).
pytestmark = [pytest.mark.graph, pytest.mark.slow]


def _bad_states(q):
    nan, inf = q.copy(), q.copy()
    nan[3], inf[0] = np.nan, np.inf
    return [joint_state_msg(NAMES, nan), joint_state_msg(NAMES, inf),
            joint_state_msg(NAMES, q[:6]),                       # missing joint_7
            joint_state_msg(NAMES + ['joint_8'], np.r_[q, 0.0]),  # unknown joint
            joint_state_msg(NAMES[:6] + ['joint_1'], q),          # duplicate name
            JointState(name=NAMES, position=list(q[:5])),          # wrong length
            joint_state_msg(NAMES, q, velocity=[0.0] * 3)]         # wrong velocity length


def _status(diagnostics, name):
    found = [s for array in diagnostics for s in array.status if s.name == name]
    return found[-1] if found else None


def test_bad_joint_states_never_reach_the_command(graph, scenario_43):
    graph.add(PlannerNode(context=graph.context, parameter_overrides=overrides(
        scenario=SCENARIO, c_constant=-5e-4, feedback_gain=0.0, autostart=True)))
    commands = graph.listen('joint_commands', JointState, STREAM)
    diagnostics = graph.listen('diagnostics', DiagnosticArray, 10)
    states = graph.probe.create_publisher(JointState, 'joint_states', STREAM)
    q = scenario_43.start_configuration
    bad = _bad_states(q)
    sent = {'bad': 0}

    def publish():
        states.publish(joint_state_msg(NAMES, q))
        states.publish(bad[sent['bad'] % len(bad)])
        sent['bad'] += 1

    graph.probe.create_timer(0.02, publish)
    graph.spin_until(lambda: len(commands) >= 40, timeout_s=15, what='40 commands')
    graph.spin_until(lambda: _status(diagnostics, 'planner') is not None
                     and int({v.key: v.value for v in
                              _status(diagnostics, 'planner').values}
                             ['rejected_joint_states']) > 0, what='rejections reported')
    jacobian = position_jacobian(scenario_43.arm, q)
    path = scenario_43.path()
    for k, command in enumerate(commands):
        velocity = np.array(command.velocity)
        assert np.all(np.isfinite(velocity)) and np.all(np.isfinite(command.position))
        if k > 0:   # every command is computed from the good configuration only
            np.testing.assert_allclose(jacobian @ velocity, path.at(k * 0.05)[1], atol=1e-12)
    status = _status(diagnostics, 'planner')
    assert status.level == DiagnosticStatus.WARN


def test_stale_joint_states_stop_the_planner_until_they_resume(graph, scenario_43):
    graph.add(PlannerNode(context=graph.context, parameter_overrides=overrides(
        scenario=SCENARIO, state_timeout_s=0.2, autostart=True)))
    commands = graph.listen('joint_commands', JointState, STREAM)
    diagnostics = graph.listen('diagnostics', DiagnosticArray, 10)
    states = graph.probe.create_publisher(JointState, 'joint_states', STREAM)
    q = scenario_43.start_configuration
    flowing = {'on': True}
    graph.probe.create_timer(0.02, lambda: flowing['on'] and states.publish(
        joint_state_msg(NAMES, q)))
    graph.spin_until(lambda: len(commands) >= 60, timeout_s=15, what='moving commands')
    assert np.abs(commands[-1].velocity).max() > 0
    flowing['on'] = False
    stopped_at = time.monotonic()
    graph.spin_until(lambda: np.all(np.array(commands[-1].velocity) == 0.0), timeout_s=2,
                     what='zero command')
    assert time.monotonic() - stopped_at < 0.2 + 0.1 + 0.05
    count = len(commands)
    graph.spin_for(0.6)
    assert len(commands) > count + 5                      # still publishing, at rest
    assert all(np.all(np.array(c.velocity) == 0.0) for c in commands[count:])
    graph.spin_until(lambda: _status(diagnostics, 'planner').message.startswith('stale'),
                     timeout_s=3, what='stale reported')
    assert _status(diagnostics, 'planner').level == DiagnosticStatus.ERROR
    flowing['on'] = True
    resumed = len(commands)
    graph.spin_until(lambda: len(commands) > resumed + 3 and np.abs(
        commands[-1].velocity).max() > 0, timeout_s=3, what='resumed motion')
    steps = np.abs(np.diff([c.velocity for c in commands[resumed - 1:]], axis=0))
    assert steps.max() <= scenario_43.arm.acceleration_limit[0] * 0.05 + 1e-12


def test_bad_joint_states_are_counted_by_the_monitor(graph):
    from fault_tolerant_planner.nodes.fault_monitor_node import FaultMonitorNode
    graph.add(FaultMonitorNode(context=graph.context))
    diagnostics = graph.listen('diagnostics', DiagnosticArray, 10)
    states = graph.probe.create_publisher(JointState, 'joint_states', STREAM)
    graph.spin_until(lambda: states.get_subscription_count(), what='monitor')
    for msg in _bad_states(np.zeros(7)):
        states.publish(msg)
    graph.spin_until(lambda: _status(diagnostics, 'fault_monitor') is not None and int({
        v.key: v.value for v in _status(diagnostics, 'fault_monitor').values}
        ['rejected_joint_states']) == 7, timeout_s=3, what='rejections reported')


def test_bad_commands_are_rejected_by_the_arm(graph):
    graph.add(SimArmNode(context=graph.context, parameter_overrides=overrides(
        scenario=SCENARIO)))
    states = graph.listen('joint_states', JointState, STREAM)
    diagnostics = graph.listen('diagnostics', DiagnosticArray, 10)
    commands = graph.probe.create_publisher(JointState, 'joint_commands', STREAM)
    graph.spin_until(lambda: states and commands.get_subscription_count(), what='arm')
    good = np.full(7, 0.01)
    bad = [joint_state_msg(NAMES, np.zeros(7), np.r_[good[:6], np.nan]),
           joint_state_msg(NAMES, np.zeros(7)),                   # no velocity
           joint_state_msg(NAMES[::-1][:6], np.zeros(6), good[:6])]
    for _ in range(15):
        commands.publish(joint_state_msg(NAMES, np.zeros(7), good))
        for msg in bad:
            commands.publish(msg)
        graph.spin_for(0.05)
    assert all(np.all(np.isfinite(s.position)) for s in states)
    np.testing.assert_allclose(states[-1].velocity, good)
    graph.spin_until(lambda: _status(diagnostics, 'sim_arm') is not None and int({
        v.key: v.value for v in _status(diagnostics, 'sim_arm').values}
        ['rejected_commands']) >= 30, timeout_s=3, what='rejections reported')


def test_locks_before_the_start_and_after_the_end(scenario_43):
    path = scenario_43.path()
    early = OnlinePlanner(scenario_43.arm, path, lambda t: 0.0, period_s=0.05)
    early.set_locked({1})
    first = early.step(0, scenario_43.start_configuration)
    # Reduced from the start; the arm was at rest, so there is no switch and no jump.
    assert first.velocity[1] == 0.0 and first.mode == Mode.REDUCED and first.jump is None
    late = OnlinePlanner(scenario_43.arm, path, lambda t: 0.0, period_s=0.05)
    late.step(path.n_steps - 1, scenario_43.start_configuration)
    assert not late.at_rest
    assert late.step(path.n_steps, scenario_43.start_configuration).mode == Mode.FINISHED
    assert late.at_rest and late.set_locked({1})
    after = late.step(path.n_steps + 3, scenario_43.start_configuration)
    assert after.mode == Mode.FINISHED and np.all(after.velocity == 0.0) and after.jump is None
    moving = OnlinePlanner(scenario_43.arm, path, lambda t: 0.0, period_s=0.05)
    moving.step(10, scenario_43.start_configuration)
    moving.set_locked({1})
    assert moving.step(11, scenario_43.start_configuration).jump is not None


# --- killed nodes ------------------------------------------------------------------------

class _Processes:

    def __init__(self, tmp_path):
        self.domain = unique_domain_id()
        self.env = ros_child_env(self.domain)
        self.tmp = tmp_path
        self.procs = {}

    def start(self, module, **params):
        args = [sys.executable, '-m', f'fault_tolerant_planner.nodes.{module}', '--ros-args']
        for key, value in params.items():
            args += ['-p', f'{key}:={value}']
        log = open(self.tmp / f'{module}.log', 'wb')
        self.procs[module] = subprocess.Popen(args, env=self.env, stdout=log,
                                              stderr=subprocess.STDOUT, start_new_session=True)

    def kill(self, module):
        os.killpg(self.procs[module].pid, signal.SIGKILL)
        self.procs[module].wait(10)

    def alive(self):
        return {m for m, p in self.procs.items() if p.poll() is None}

    def stop_all(self):
        for process in self.procs.values():
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGINT)
        for process in self.procs.values():
            try:
                process.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)


@pytest.fixture
def loop(tmp_path):
    processes = _Processes(tmp_path)
    context = Context()
    rclpy.init(context=context, domain_id=processes.domain)
    node = rclpy.create_node('watch', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    seen = {'joint_states': [], 'joint_commands': []}
    for topic, store in seen.items():
        node.create_subscription(JointState, topic, store.append, STREAM)
    processes.start('recorder_node', output=str(tmp_path / 'bag'))
    processes.start('fault_monitor_node')
    processes.start('planner_node', scenario=SCENARIO, autostart=True)
    processes.start('sim_arm_node', scenario=SCENARIO)

    def spin_until(predicate, timeout_s, what):
        wait_until(predicate, timeout_s=timeout_s, what=what, executor=executor)

    spin_until(lambda: len(seen['joint_commands']) > 30, 30, 'the loop to run')
    yield processes, seen, spin_until
    processes.stop_all()
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=context)


def _at_rest(states):
    return bool(states) and np.all(np.array(states[-1].velocity) == 0.0)


def test_killed_planner_leaves_the_arm_at_rest(loop):
    processes, seen, spin_until = loop
    assert not _at_rest(seen['joint_states'])
    processes.kill('planner_node')
    killed = time.monotonic()
    spin_until(lambda: _at_rest(seen['joint_states']), 5, 'the arm to stop')
    # The arm's command timeout (0.5 s), with a second of slack for a loaded machine.
    assert time.monotonic() - killed < 0.5 + 1.0
    assert processes.alive() == {'recorder_node', 'fault_monitor_node', 'sim_arm_node'}


def test_killed_arm_makes_the_planner_hold_still(loop):
    processes, seen, spin_until = loop
    processes.kill('sim_arm_node')
    killed = time.monotonic()
    spin_until(lambda: np.all(np.array(seen['joint_commands'][-1].velocity) == 0.0), 5,
               'zero commands')
    # The planner's state timeout (0.5 s), with a second of slack for a loaded machine.
    assert time.monotonic() - killed < 0.5 + 1.0
    assert processes.alive() == {'recorder_node', 'fault_monitor_node', 'planner_node'}


@pytest.mark.parametrize('victim', ['fault_monitor_node', 'recorder_node'])
def test_killed_monitor_or_recorder_leaves_the_loop_running(loop, victim):
    processes, seen, spin_until = loop
    processes.kill(victim)
    count, states = len(seen['joint_commands']), len(seen['joint_states'])
    spin_until(lambda: len(seen['joint_commands']) > count + 20, 5, 'more commands')
    # The task goes on: the planner commands motion and the arm moves after the kill (a
    # single late joint state under load may make the planner hold one tick: not checked).
    assert sum(np.abs(c.velocity).max() > 0 for c in seen['joint_commands'][count:]) >= 10
    assert any(np.abs(m.velocity).max() > 0 for m in seen['joint_states'][states:])
    assert victim not in processes.alive() and len(processes.alive()) == 3
