"""A real ROS graph on a private rclpy Context for in-process node tests."""

import time

from conftest import unique_domain_id
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from ros_fixtures import wait_until
from sensor_msgs.msg import JointState

NAMES = [f'joint_{i}' for i in range(1, 8)]


class Graph:
    """A private context, an executor and a probe node to publish and listen."""

    def __init__(self) -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=unique_domain_id())
        self.executor = SingleThreadedExecutor(context=self.context)
        self.probe = rclpy.create_node('probe', context=self.context)
        self.executor.add_node(self.probe)
        self.received: dict[str, list] = {}

    def add(self, node):
        self.executor.add_node(node)
        return node

    def listen(self, topic, msg_type, qos):
        self.received[topic] = []
        self.probe.create_subscription(msg_type, topic, self.received[topic].append, qos)
        return self.received[topic]

    def spin_until(self, predicate, timeout_s=10.0, what='condition'):
        wait_until(predicate, timeout_s=timeout_s, what=what, executor=self.executor)

    def spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def close(self):
        for node in list(self.executor.get_nodes()):
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()
        rclpy.shutdown(context=self.context)


def joint_state_msg(names, position, velocity=None):
    msg = JointState(name=list(names), position=[float(v) for v in position])
    if velocity is not None:
        msg.velocity = [float(v) for v in velocity]
    return msg


def overrides(**values):
    return [Parameter(k, value=v) for k, v in values.items()]
