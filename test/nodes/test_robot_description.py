"""The nodes on a URDF arm from robot_description, and the ros2_control velocity command."""

import re
import subprocess
import sys

from conftest import CONFIG, ros_child_env, unique_domain_id
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fault_tolerant_planner import topics
from fault_tolerant_planner.core.arm_file import load_arm_model
from fault_tolerant_planner.core.kinematics import position_jacobian
from fault_tolerant_planner.core.scenario import load_scenario
from fault_tolerant_planner.nodes.fault_monitor_node import FaultMonitorNode
from fault_tolerant_planner.nodes.planner_node import PlannerNode
from fault_tolerant_planner.nodes.qos import LATCHED, PROFILES, STREAM
from fault_tolerant_planner.nodes.sim_arm_node import SimArmNode
from graph_support import joint_state_msg, overrides
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger
import yaml

pytestmark = pytest.mark.graph

PANDA_URDF = (CONFIG / 'panda_arm.urdf').read_text()
SCENARIO = str(CONFIG / 'scenario_panda.yaml')
CK = str(CONFIG / 'ck_scenario_panda_panda_joint4.yaml')
PANDA = load_arm_model(CONFIG / 'panda_arm.yaml')
SHUFFLED = [PANDA.joint_names[k] for k in (6, 2, 0, 5, 1, 4, 3)]


def _values(status) -> dict:
    return {v.key: v.value for v in status.values}


def _diagnostics_of(graph, name: str) -> list:
    found = []
    graph.probe.create_subscription(
        DiagnosticArray, topics.DIAGNOSTICS.name,
        lambda msg: found.extend(s for s in msg.status if s.name == name),
        PROFILES[topics.DIAGNOSTICS])
    return found


def _start(graph, client):
    future = client.call_async(Trigger.Request())
    graph.spin_until(future.done, what='start response')
    return future.result()


def test_planner_and_sim_arm_on_the_panda_from_a_robot_description_parameter(graph):
    common = {'scenario': SCENARIO, 'arm_source': 'parameter',
              'robot_description': PANDA_URDF}
    arm = graph.add(SimArmNode(context=graph.context, parameter_overrides=overrides(**common)))
    graph.add(PlannerNode(context=graph.context, parameter_overrides=overrides(
        **common, coefficient_file=CK, feedback_gain=0.0, autostart=True)))
    commands = graph.listen(topics.JOINT_COMMANDS.name, JointState, STREAM)
    diagnostics = _diagnostics_of(graph, 'planner')
    graph.spin_until(lambda: len(commands) >= 10 and diagnostics, what='10 commands')
    scenario = load_scenario(SCENARIO)
    assert arm.joint_names == PANDA.joint_names == tuple(commands[0].name)
    # Open loop with the arm at the start: the first command solves J(q0) qd = xd(0).
    np.testing.assert_allclose(
        position_jacobian(PANDA, scenario.start_configuration) @ commands[0].velocity,
        scenario.path().at(0.0)[1], atol=1e-12)
    values = _values(diagnostics[-1])
    assert values['arm_source'] == 'robot_description parameter'
    assert values['arm_joints'] == '7' and values['tip_link'] == 'panda_hand_tcp'
    assert values['c_source'].endswith('ck_scenario_panda_panda_joint4.yaml')


def test_topic_source_waits_rejects_bad_input_and_refuses_a_change_mid_task(graph, capfd):
    node = graph.add(PlannerNode(context=graph.context, parameter_overrides=overrides(
        scenario=SCENARIO, arm_source='topic', coefficient_file=CK, feedback_gain=0.0)))
    arm = graph.add(SimArmNode(context=graph.context, parameter_overrides=overrides(
        scenario=SCENARIO, arm_source='topic')))
    status = graph.listen(topics.STATUS.name, DiagnosticStatus, PROFILES[topics.STATUS])
    commands = graph.listen(topics.JOINT_COMMANDS.name, JointState, STREAM)
    states = graph.listen(topics.JOINT_STATES.name, JointState, STREAM)
    start = graph.probe.create_client(Trigger, topics.START_SERVICE)
    graph.spin_until(lambda: status and start.service_is_ready(), what='status and service')
    assert 'waiting for robot_description' in status[-1].message
    answer = _start(graph, start)
    assert not answer.success and answer.message == 'waiting for robot_description'
    graph.spin_for(0.3)
    assert commands == [] and states == []          # no arm yet: nothing is published
    description = graph.probe.create_publisher(String, topics.ROBOT_DESCRIPTION.name, LATCHED)
    capfd.readouterr()
    description.publish(String(data=PANDA_URDF[:300]))          # does not parse
    graph.spin_for(0.5)
    assert node.planner is None and arm.joint_names == ()
    rejected = [line for line in capfd.readouterr().err.splitlines()
                if 'robot_description rejected' in line]
    assert len(rejected) == 2 and all('does not parse' in line for line in rejected)
    description.publish(String(data=PANDA_URDF))                # latched: both take it
    graph.spin_until(lambda: node.planner is not None and states, what='the arm')
    assert 'waiting for the first joint state' in status[-1].message
    assert _values(status[-1])['arm_source'] == 'robot_description topic'
    assert _start(graph, start).success
    graph.spin_until(lambda: len(commands) >= 5, what='commands')
    assert _values(status[-1])['state'] == 'moving'
    # A different description while the task moves is kept out.
    longer = PANDA_URDF.replace('xyz="0 0 0.333"', 'xyz="0 0 0.4"', 1)
    assert longer != PANDA_URDF
    planner_before = node.planner
    description.publish(String(data=longer))
    graph.spin_for(0.3)
    assert node.planner is planner_before and node.rejected['robot_descriptions'] == 2
    lines = [line for line in capfd.readouterr().err.splitlines()
             if 'robot_description changed while the task is moving' in line]
    assert len(lines) == 1
    count = len(commands)
    graph.spin_until(lambda: len(commands) >= count + 5, what='the task goes on')


def test_forward_commands_in_a_shuffled_order_drive_sim_arm_like_joint_commands(graph):
    # One planner publishes both; arm A reads joint_commands (and feeds the planner), arm B
    # reads the Float64MultiArray in the shuffled order and publishes on another topic.
    graph.add(PlannerNode(context=graph.context, parameter_overrides=overrides(
        scenario=SCENARIO, coefficient_file=CK, autostart=True, command_interface='both',
        command_joints=SHUFFLED)))
    graph.add(SimArmNode(context=graph.context, parameter_overrides=overrides(
        scenario=SCENARIO)))
    graph.add(SimArmNode(context=graph.context, cli_args=[
        '--ros-args', '-r', '__node:=sim_arm_b', '-r', 'joint_states:=joint_states_b'],
        parameter_overrides=overrides(scenario=SCENARIO, command_interface='forward_velocity',
                                      command_joints=SHUFFLED)))
    forward = graph.listen(topics.FORWARD_COMMANDS.name, Float64MultiArray, STREAM)
    commands = graph.listen(topics.JOINT_COMMANDS.name, JointState, STREAM)
    a = graph.listen(topics.JOINT_STATES.name, JointState, STREAM)
    b = graph.listen('joint_states_b', JointState, STREAM)
    graph.spin_until(lambda: len(commands) >= 30, timeout_s=15, what='30 commands')
    # Each Float64MultiArray is the JointState command in the order of command_joints.
    for joint_state, array in zip(commands[:30], forward[:30]):
        by_name = dict(zip(joint_state.name, joint_state.velocity))
        assert list(array.data) == [by_name[name] for name in SHUFFLED]
    # Both arms integrated the same velocities, by joint name, over the same time.
    latest_a, latest_b = a[-1], b[-1]
    assert list(latest_b.name) == list(PANDA.joint_names)
    velocities_a = {tuple(m.velocity) for m in a}
    assert {tuple(m.velocity) for m in b[-20:]} <= velocities_a
    start = load_scenario(SCENARIO).start_configuration
    moved_a = np.array(latest_a.position) - start
    moved_b = np.array(latest_b.position) - start
    assert np.linalg.norm(moved_a) > 1e-3
    np.testing.assert_allclose(moved_b, moved_a, atol=0.05 * np.abs(moved_a).max())


def test_fault_monitor_detects_a_lock_from_forward_commands(graph):
    monitor = graph.add(FaultMonitorNode(context=graph.context, parameter_overrides=overrides(
        arm=str(CONFIG / 'panda_arm.yaml'), command_interface='forward_velocity',
        command_joints=SHUFFLED, detection_ticks=3, settle_s=0.0)))
    locked = graph.listen(topics.LOCKED_JOINTS.name, JointState, LATCHED)
    forward = graph.probe.create_publisher(Float64MultiArray, topics.FORWARD_COMMANDS.name,
                                           STREAM)
    states = graph.probe.create_publisher(JointState, topics.JOINT_STATES.name, STREAM)
    graph.spin_until(lambda: locked and forward.get_subscription_count()
                     and states.get_subscription_count(), what='monitor')
    commanded = np.full(7, 0.05)                  # arm order; panda_joint3 does not move
    measured = commanded.copy()
    measured[2] = 0.0
    order = [PANDA.joint_names.index(name) for name in SHUFFLED]
    for _ in range(10):
        forward.publish(Float64MultiArray(data=[float(commanded[k]) for k in order]))
        graph.spin_for(0.02)
        states.publish(joint_state_msg(PANDA.joint_names, np.zeros(7), measured))
        graph.spin_for(0.03)
    graph.spin_until(lambda: len(locked) >= 2, what='the detected lock')
    assert list(locked[-1].name) == ['panda_joint3'] and list(monitor.locked) == ['panda_joint3']


def _bad(text: str) -> dict:
    return {'arm_source': 'parameter', 'robot_description': text}


AMBIGUOUS = PANDA_URDF.replace('panda_hand_tcp', 'tcp').replace(
    '</robot>', '<link name="camera"/><joint name="camera_mount" type="fixed"><parent '
    'link="panda_link8"/><child link="camera"/></joint></robot>')
PRISMATIC = re.sub(r'(<joint name="panda_joint4" type=")revolute', r'\1prismatic', PANDA_URDF)
NO_LIMIT = re.sub(r'(<joint name="panda_joint3".*?)<limit[^>]*/>', r'\1', PANDA_URDF,
                  flags=re.S)


@pytest.mark.parametrize('module, params, message', [
    ('planner_node', _bad(PANDA_URDF[:300]), 'does not parse'),
    ('planner_node', _bad(AMBIGUOUS), 'tip_link: ambiguous: 2 candidate tip links below '
                                      "'panda_link0' ('camera', 'tcp')"),
    ('planner_node', _bad(PRISMATIC), "joint 'panda_joint4': type 'prismatic' is not supported"),
    ('planner_node', {**_bad(PANDA_URDF), 'tip_link': 'panda_link3'}, 'has 3 revolute joints'),
    ('planner_node', _bad(NO_LIMIT), "joint 'panda_joint3': missing <limit velocity"),
    ('planner_node', _bad(''), 'robot_description: is empty'),
    ('planner_node', {'command_joints': SHUFFLED[:6]}, 'is not a permutation'),
    ('planner_node', {'command_interface': 'effort'}, 'command_interface: must be one of'),
    ('sim_arm_node', _bad(PRISMATIC), "type 'prismatic' is not supported"),
    ('sim_arm_node', {'arm_source': 'topic', 'publish_robot_description': True},
     'publish_robot_description'),
    ('fault_monitor_node', _bad(NO_LIMIT), 'missing <limit velocity'),
])
def test_a_bad_description_stops_the_node_with_one_line(module, params, message, tmp_path):
    name = {'planner_node': 'planner', 'sim_arm_node': 'sim_arm',
            'fault_monitor_node': 'fault_monitor'}[module]
    values = {'scenario': SCENARIO, **params} if module != 'fault_monitor_node' else params
    params_file = tmp_path / 'params.yaml'
    params_file.write_text(yaml.safe_dump({name: {'ros__parameters': values}}))
    done = subprocess.run(
        [sys.executable, '-m', f'fault_tolerant_planner.nodes.{module}', '--ros-args',
         '--params-file', str(params_file)],
        capture_output=True, text=True, timeout=60, env=ros_child_env(unique_domain_id()))
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert done.returncode == 2, done.stderr
    assert len(lines) == 1 and lines[0].startswith(f'[{name}] cannot start: ')
    assert message in lines[0]


def test_sim_arm_publishes_the_urdf_it_was_built_from(graph):
    graph.add(SimArmNode(context=graph.context, parameter_overrides=overrides(
        scenario=SCENARIO, publish_robot_description=True)))
    graph.add(SimArmNode(context=graph.context, cli_args=[
        '--ros-args', '-r', '__ns:=/dh'], parameter_overrides=overrides(
        scenario=str(CONFIG / 'scenario_4_3.yaml'), publish_robot_description=True)))
    panda = graph.listen(topics.ROBOT_DESCRIPTION.name, String, LATCHED)
    dh = graph.listen('/dh/' + topics.ROBOT_DESCRIPTION.name, String, LATCHED)
    graph.spin_until(lambda: panda and dh, what='latched descriptions')
    assert panda[-1].data == PANDA_URDF
    # The DH arm's export is the same chain: same FK and Jacobian as the DH model.
    from fault_tolerant_planner.core.kinematics import forward_kinematics
    from fault_tolerant_planner.core.urdf_chain import arm_from_urdf_string
    exported = arm_from_urdf_string(dh[-1].data)
    model = load_arm_model(CONFIG / 'ssrms_arm.yaml')
    q = np.linspace(-1.0, 1.0, 7)
    assert exported.joint_names == model.joint_names
    np.testing.assert_allclose(forward_kinematics(exported, q), forward_kinematics(model, q),
                               atol=1e-12)
    np.testing.assert_allclose(position_jacobian(exported, q), position_jacobian(model, q),
                               atol=1e-12)


def test_the_graph_runs_on_the_description_sim_arm_publishes(graph):
    # sim_arm publishes the URDF export of the paper's DH arm; the planner and the monitor take
    # their arm from it. It is the scenario's own arm, so the 4.3 c_k(t) file still applies.
    scenario = str(CONFIG / 'scenario_4_3.yaml')
    graph.add(SimArmNode(context=graph.context, parameter_overrides=overrides(
        scenario=scenario, publish_robot_description=True)))
    planner = graph.add(PlannerNode(context=graph.context, parameter_overrides=overrides(
        scenario=scenario, arm_source='topic', autostart=True,
        coefficient_file=str(CONFIG / 'ck_scenario_4_3_joint_2.yaml'))))
    monitor = graph.add(FaultMonitorNode(context=graph.context, parameter_overrides=overrides(
        arm_source='topic')))
    commands = graph.listen(topics.JOINT_COMMANDS.name, JointState, STREAM)
    graph.spin_until(lambda: len(commands) >= 5, what='commands on the published arm')
    dh = load_arm_model(CONFIG / 'ssrms_arm.yaml')
    assert planner.joint_names == monitor.joint_names == dh.joint_names
    assert planner.arm_values['arm_source'] == 'robot_description topic'
    assert planner.c_source.endswith('ck_scenario_4_3_joint_2.yaml')


def test_forward_velocity_alone_publishes_no_joint_commands_and_waits_for_its_subscriber(graph):
    graph.add(PlannerNode(context=graph.context, parameter_overrides=overrides(
        scenario=SCENARIO, coefficient_file=CK, command_interface='forward_velocity',
        command_topic='/arm/velocity_controller/commands', wait_for_subscribers=1)))
    joint_commands = graph.listen(topics.JOINT_COMMANDS.name, JointState, STREAM)
    states = graph.probe.create_publisher(JointState, topics.JOINT_STATES.name, STREAM)
    start = graph.probe.create_client(Trigger, topics.START_SERVICE)
    q = load_scenario(SCENARIO).start_configuration
    graph.probe.create_timer(0.02, lambda: states.publish(joint_state_msg(PANDA.joint_names,
                                                                          q)))
    graph.spin_until(start.service_is_ready, what='service')
    answer = _start(graph, start)
    assert not answer.success and answer.message == (
        'waiting for 1 subscribers of /arm/velocity_controller/commands (0 matched)')
    forward = graph.listen('/arm/velocity_controller/commands', Float64MultiArray, STREAM)
    graph.spin_until(lambda: _start(graph, start).success, what='the start')
    graph.spin_until(lambda: len(forward) >= 5, what='forward commands')
    assert joint_commands == [] and len(forward[0].data) == 7
