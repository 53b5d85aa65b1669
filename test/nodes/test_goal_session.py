"""The README's goal line on the nodes as ``ros2 launch`` starts them: published once, recorded."""

import time

from conftest import unique_domain_id
from diagnostic_msgs.msg import DiagnosticStatus
from fault_tolerant_planner import topics
from fault_tolerant_planner.core.kinematics import forward_kinematics
from fault_tolerant_planner.core.scenario import load_scenario
from fault_tolerant_planner.nodes.qos import PROFILES
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from session_support import bag_counts, CONFIG, Session, topic_pub_once

pytestmark = [pytest.mark.graph, pytest.mark.slow]


def pub_goal_once(point, frame, env) -> int:
    """``ros2 topic pub --once -w 2 /planner/goal ...``: the planner and the recorder hear it."""
    return topic_pub_once('/' + topics.GOAL.name, 'geometry_msgs/msg/PointStamped', {
        'header': {'frame_id': frame},
        'point': dict(zip('xyz', (float(v) for v in point)))}, env, wait_matching=2)


def test_a_goal_published_once_is_planned_reached_and_recorded(tmp_path):
    domain = unique_domain_id()
    session = Session(tmp_path, domain)
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node('watcher', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    status, states = [], []
    node.create_subscription(DiagnosticStatus, topics.STATUS.name,
                             lambda m: status.append({v.key: v.value for v in m.values}),
                             PROFILES[topics.STATUS])
    node.create_subscription(JointState, topics.JOINT_STATES.name, states.append,
                             PROFILES[topics.JOINT_STATES])

    def spin_until(predicate, what, timeout_s=60.0):
        deadline = time.monotonic() + timeout_s
        while not predicate():
            assert session.alive() == set(session.processes), f'a node exited: {what}'
            assert time.monotonic() < deadline, f'timed out waiting for {what}'
            executor.spin_once(timeout_sec=0.02)
    goal = np.array([7.9, 2.3, 4.0])
    session.start()
    try:
        spin_until(lambda: status and status[-1]['state'] == 'idle' and states, 'idle')
        assert pub_goal_once(goal, 'world', session.env) == 0
        spin_until(lambda: status[-1]['state'] == 'rejected', 'the frame rejection')
        assert "frame 'world'" in status[-1]['reason']
        assert pub_goal_once(goal, 'base', session.env) == 0
        spin_until(lambda: status[-1]['state'] == 'done', 'the goal reached', 90.0)
        executor.spin_once(timeout_sec=0.5)
    finally:
        codes = session.stop()
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
    assert codes == {name: 0 for name in session.processes}
    done = status[-1]
    assert done['goal'] == 'point (7.9, 2.3, 4) m' and done['method'] == 'direct'
    assert float(done['goal_latency_s']) < 1.0
    arm = load_scenario(CONFIG / 'scenario_4_3.yaml').arm
    state = states[-1]
    q = np.array([state.position[list(state.name).index(n)] for n in arm.joint_names])
    threshold = load_scenario(CONFIG / 'scenario_4_3.yaml').position_threshold
    assert np.all(np.abs(forward_kinematics(arm, q) - goal) <= threshold)
    bag, = session.bags()
    assert bag_counts(bag)['/' + topics.GOAL.name] == 2     # both goals, from their own process
