"""Each node in-process on a real ROS graph with a private rclpy Context."""

import subprocess
import sys
import time

from conftest import CONFIG, ros_child_env, unique_domain_id
from diagnostic_msgs.msg import DiagnosticStatus
from fault_tolerant_planner import topics
from fault_tolerant_planner.core.kinematics import position_jacobian
from fault_tolerant_planner.nodes.fault_monitor_node import FaultMonitorNode
from fault_tolerant_planner.nodes.planner_node import PlannerNode
from fault_tolerant_planner.nodes.qos import EVENT, LATCHED, PROFILES, STREAM
from fault_tolerant_planner.nodes.sim_arm_node import SimArmNode
from graph_support import joint_state_msg, NAMES, overrides
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
import yaml


def test_sim_arm_integrates_commands_and_freezes_a_locked_joint(graph, scenario_43):
    arm = graph.add(SimArmNode(context=graph.context, parameter_overrides=overrides(
        scenario=str(CONFIG / 'scenario_4_3.yaml'), command_timeout_s=0.3)))
    states = graph.listen('joint_states', JointState, STREAM)
    graph.spin_until(lambda: states, what='joint_states')
    np.testing.assert_allclose(states[-1].position, scenario_43.start_configuration)
    commands = graph.probe.create_publisher(JointState, 'joint_commands', STREAM)
    lock = graph.probe.create_publisher(String, 'fault/joint_lock', EVENT)
    velocity = np.array([0.01, -0.02, 0.03, 0.0, 0.01, 0.0, 0.02])
    order = [6, 0, 5, 1, 4, 2, 3]                       # names in another order
    graph.spin_until(lambda: commands.get_subscription_count() > 0, what='arm subscription')
    start = np.array(states[-1].position)
    t0 = time.monotonic()
    for _ in range(20):
        commands.publish(joint_state_msg([NAMES[k] for k in order], np.zeros(7), velocity[order]))
        graph.spin_for(0.05)
    elapsed = time.monotonic() - t0
    moved = np.array(states[-1].position) - start
    np.testing.assert_allclose(moved, velocity * elapsed, rtol=0.15, atol=2e-4)
    lock.publish(String(data='joint_3'))
    lock.publish(String(data='joint_99'))          # ignored: not a joint of the arm
    graph.spin_for(0.1)
    frozen = states[-1].position[2]
    for _ in range(6):
        commands.publish(joint_state_msg(NAMES, np.zeros(7), velocity))
        graph.spin_for(0.05)
    assert states[-1].position[2] == frozen and states[-1].velocity[2] == 0.0
    assert states[-1].position[0] > start[0]
    # No command for longer than the timeout: the arm stops.
    graph.spin_for(0.5)
    assert np.all(np.array(states[-1].velocity) == 0.0)
    assert arm.locked == {2}


def test_fault_monitor_validates_and_latches_the_locked_set(graph):
    graph.add(FaultMonitorNode(context=graph.context, parameter_overrides=overrides(
        arm=str(CONFIG / 'ssrms_arm.yaml'))))
    locked = graph.listen('planner/locked_joints', JointState, LATCHED)
    states = graph.probe.create_publisher(JointState, 'joint_states', STREAM)
    lock = graph.probe.create_publisher(String, 'fault/joint_lock', EVENT)
    graph.spin_until(lambda: locked, what='initial locked set')
    assert list(locked[-1].name) == []
    q = np.linspace(-1, 1, 7)
    graph.spin_until(lambda: states.get_subscription_count() and lock.get_subscription_count(),
                     what='monitor subscriptions')
    states.publish(joint_state_msg(NAMES, q))
    graph.spin_for(0.1)
    for bad in ('joint_99', '', 'JOINT_2'):
        lock.publish(String(data=bad))
    graph.spin_for(0.2)
    assert len(locked) == 1
    lock.publish(String(data='joint_2'))
    graph.spin_until(lambda: len(locked) == 2, what='locked set')
    assert list(locked[-1].name) == ['joint_2']
    assert locked[-1].position[0] == pytest.approx(q[1])
    lock.publish(String(data='joint_2'))            # idempotent
    lock.publish(String(data='joint_5'))
    graph.spin_until(lambda: len(locked) == 3, what='second lock')
    graph.spin_for(0.2)
    assert len(locked) == 3 and list(locked[-1].name) == ['joint_2', 'joint_5']


def test_planner_tracks_and_switches_to_the_reduced_jacobian(graph, scenario_43):
    graph.add(PlannerNode(context=graph.context, parameter_overrides=overrides(
        scenario=str(CONFIG / 'scenario_4_3.yaml'), c_constant=-5e-4, feedback_gain=0.0,
        autostart=True)))
    commands = graph.listen('joint_commands', JointState, STREAM)
    states = graph.probe.create_publisher(JointState, 'joint_states', STREAM)
    locked = graph.probe.create_publisher(JointState, 'planner/locked_joints', LATCHED)
    graph.spin_for(0.3)
    assert commands == []                           # waits for the arm
    q = scenario_43.start_configuration
    order = [3, 1, 0, 2, 6, 5, 4]
    # A fixed configuration keeps arriving (names in another order than the arm's).
    shuffled = [NAMES[k] for k in order]
    graph.probe.create_timer(0.02, lambda: states.publish(joint_state_msg(shuffled, q[order])))
    graph.spin_until(lambda: len(commands) >= 50, timeout_s=10, what='50 commands')
    path = scenario_43.path()
    jacobian = position_jacobian(scenario_43.arm, q)
    for k in (10, 40):
        _, xd = path.at(k * 0.05)
        np.testing.assert_allclose(jacobian @ np.array(commands[k].velocity), xd, atol=1e-12)
    locked.publish(JointState(name=['joint_2'], position=[float(q[1])]))
    graph.spin_until(lambda: len(commands) >= 70, timeout_s=10, what='20 more commands')
    after = [c for c in commands if c.velocity[1] == 0.0]
    assert len(after) >= 15
    jr = np.delete(jacobian, 1, axis=1)
    velocity = np.array(after[-1].velocity)
    k = commands.index(after[-1])
    np.testing.assert_allclose(jr @ np.delete(velocity, 1), path.at(k * 0.05)[1], atol=1e-12)


@pytest.mark.parametrize('module, params, message', [
    ('planner_node', ['scenario:=/nonexistent/s.yaml'], 'cannot read'),
    ('planner_node', ['rate_hz:=0.0'], 'rate_hz'),
    ('planner_node', ['coefficient_file:=' + str(CONFIG / 'ssrms_arm.yaml')], 'format'),
    ('sim_arm_node', ['command_timeout_s:=-1.0'], 'command_timeout_s'),
    ('fault_monitor_node', ['arm:=/nonexistent/arm.yaml'], 'cannot read'),
])
def test_bad_configuration_stops_the_node_with_a_message(module, params, message):
    args = [sys.executable, '-m', f'fault_tolerant_planner.nodes.{module}', '--ros-args']
    for p in params:
        args += ['-p', p]
    done = subprocess.run(args, capture_output=True, text=True, timeout=30,
                          env=ros_child_env(unique_domain_id()))
    assert done.returncode == 2
    assert message in done.stderr and 'cannot start' in done.stderr
    assert 'Traceback' not in done.stderr


def test_planner_warns_about_a_no_gain_file_and_waits_for_its_start(graph, tmp_path):
    data = yaml.safe_load((CONFIG / 'ck_scenario_4_3_joint_2.yaml').read_text())
    data['no_gain'] = True
    ck = tmp_path / 'ck_no_gain.yaml'
    ck.write_text(yaml.safe_dump(data))
    node = graph.add(PlannerNode(context=graph.context, parameter_overrides=overrides(
        scenario=str(CONFIG / 'scenario_4_3.yaml'), coefficient_file=str(ck),
        wait_for_subscribers=1)))
    status = graph.listen('planner/status', DiagnosticStatus, PROFILES[topics.STATUS])
    commands = graph.listen('joint_commands', JointState, STREAM)
    states = graph.probe.create_publisher(JointState, 'joint_states', STREAM)
    start = graph.probe.create_client(Trigger, 'planner/start')
    graph.spin_until(lambda: status and start.service_is_ready(), what='status and service')
    values = {v.key: v.value for v in status[-1].values}
    assert status[-1].level == DiagnosticStatus.WARN and 'no gain' in values['compensation']
    graph.probe.create_timer(0.02, lambda: states.publish(joint_state_msg(NAMES, np.zeros(7))))
    graph.spin_for(0.5)
    assert commands == [] and values['state'] == 'idle'         # no task without a start

    def call():
        future = start.call_async(Trigger.Request())
        graph.spin_until(future.done, what='start response')
        return future.result()
    # The listener above is the one subscriber it waits for.
    graph.spin_until(lambda: node.outputs.command_pub.get_subscription_count() >= 1, what='match')
    assert call().success
    assert not call().success
    graph.spin_until(lambda: len(commands) > 3, what='commands after the start')
    assert {v.key: v.value for v in status[-1].values}['state'] == 'moving'
