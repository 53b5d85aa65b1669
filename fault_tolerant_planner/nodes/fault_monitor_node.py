"""Fault monitor: turns lock reports on ``fault/joint_lock`` into the planner's locked set."""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from fault_tolerant_planner.core.arm_model import load_arm_model
from fault_tolerant_planner.nodes.conversions import (
    MessageError, diagnostics, joint_positions, joint_state)
from fault_tolerant_planner.nodes.node_support import declare, run_node
from fault_tolerant_planner.nodes.qos import (
    EVENT, LATCHED, STREAM, TOPIC_DIAGNOSTICS, TOPIC_LOCK, TOPIC_LOCKED, TOPIC_STATES)
from fault_tolerant_planner.paths import config_file


class FaultMonitorNode(Node):
    """Validates lock reports, records lock angles, publishes the locked set (latched)."""

    def __init__(self, **node_options) -> None:
        """Declare parameters, load the arm's joint names, connect the topics.

        :param node_options: passed to :class:`rclpy.node.Node` (context, overrides, ...).
        """
        super().__init__('fault_monitor', **node_options)
        arm_file = declare(self, 'arm', 'ssrms_arm.yaml',
                           'Arm model YAML (name in config/ or path)')
        self.joint_names = load_arm_model(config_file(arm_file)).joint_names
        self.latest_q = None
        self.locked: dict[str, float] = {}
        self.rejected = 0
        self.last_event = 'no lock reported'
        self.locked_pub = self.create_publisher(JointState, TOPIC_LOCKED, LATCHED)
        self.diag_pub = self.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS, 10)
        self.create_subscription(String, TOPIC_LOCK, self.on_lock, EVENT)
        self.create_subscription(JointState, TOPIC_STATES, self.on_state, STREAM)
        self.create_timer(1.0, self.on_diagnostics)
        self.publish_locked()

    def on_state(self, msg: JointState) -> None:
        """Keep the latest measured configuration, for the lock angles."""
        try:
            self.latest_q, _ = joint_positions(msg, self.joint_names)
        except MessageError as exc:
            self.get_logger().warning(f'joint state rejected: {exc}',
                                      throttle_duration_sec=1.0)

    def on_lock(self, msg: String) -> None:
        """Validate a lock report and publish the new locked set."""
        name = msg.data.strip()
        if name not in self.joint_names:
            self.rejected += 1
            self.last_event = f'rejected lock report {msg.data!r}: not a joint of the arm'
            self.get_logger().error(self.last_event, throttle_duration_sec=1.0)
            self.on_diagnostics()
            return
        if name in self.locked:
            self.last_event = f'{name} already locked'
            self.get_logger().info(self.last_event)
            return
        index = self.joint_names.index(name)
        angle = float(self.latest_q[index]) if self.latest_q is not None else float('nan')
        self.locked[name] = angle
        self.last_event = f'{name} locked at {angle:.6f} rad'
        self.get_logger().warning(self.last_event)
        self.publish_locked()
        self.on_diagnostics()

    def publish_locked(self) -> None:
        """Publish the locked set: names and lock angles (rad), in arm order."""
        names = tuple(j for j in self.joint_names if j in self.locked)
        angles = [self.locked[j] for j in names]
        self.locked_pub.publish(joint_state(names, angles, [0.0] * len(names),
                                            self.get_clock().now().to_msg()))

    def on_diagnostics(self) -> None:
        """Report the locked set and the last event."""
        level = DiagnosticStatus.WARN if self.locked else DiagnosticStatus.OK
        self.diag_pub.publish(diagnostics(
            self.get_clock().now().to_msg(), 'fault_monitor', 'fault_monitor', level,
            self.last_event, {'locked_joints': list(self.locked),
                              'lock_angles_rad': list(self.locked.values()),
                              'rejected_reports': self.rejected}))


def main(args: list[str] | None = None) -> int:
    """Run the fault monitor."""
    return run_node(FaultMonitorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
