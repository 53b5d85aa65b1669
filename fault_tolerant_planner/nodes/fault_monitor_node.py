"""
Fault monitor: turns lock reports on ``fault/joint_lock`` into the planner's locked set.

It also detects a lock with no report: a joint whose measured velocity stays near zero while
its commanded velocity does not, for ``detection_ticks`` joint states in a row
(:mod:`fault_tolerant_planner.core.lock_detector`). A stalled or silent command stream is never
evidence of a lock: samples taken while commands are stale, just after a gap, or out of step
with the joint state's stamp are ignored (and counted on ``diagnostics``).

Its joints come from ``arm`` or a ``robot_description`` parameter or topic
(:mod:`~fault_tolerant_planner.nodes.arm_source`; with the topic it ignores everything until a
description arrives, and rejects a later one with other joints). It reads the commanded
velocities where the planner publishes them: ``joint_commands``, or with ``command_interface:
forward_velocity`` the Float64MultiArray of a ros2_control controller
(:mod:`~fault_tolerant_planner.nodes.command_interface`).
"""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fault_tolerant_planner import topics
from fault_tolerant_planner.core.arm_file import load_arm_model
from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.core.lock_detector import LockDetector
from fault_tolerant_planner.nodes import arm_source
from fault_tolerant_planner.nodes.command_interface import (
    declare_command_parameters, forward_velocity, subscribe_commands)
from fault_tolerant_planner.nodes.conversions import (
    diagnostics, joint_positions, joint_state, MessageError)
from fault_tolerant_planner.nodes.node_support import PackageNode, run_node
from fault_tolerant_planner.nodes.qos import PROFILES
from fault_tolerant_planner.paths import config_file
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

NODE_NAME = 'fault_monitor'


def _seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


class FaultMonitorNode(PackageNode):
    """Validates lock reports, records lock angles, publishes the locked set (latched)."""

    def __init__(self, **node_options) -> None:
        """
        Declare parameters, load the arm's joint names, connect the topics.

        :param node_options: passed to :class:`rclpy.node.Node` (context, overrides, ...).
        """
        super().__init__(NODE_NAME, **node_options)
        declare = self.declare_checked
        arm_file = declare('arm', 'ssrms_arm.yaml', 'Arm model YAML (name in config/ or path)')
        detect = declare('detect_locks', True,
                         'Also detect locks from joint states and commands alone')
        ticks = declare('detection_ticks', 5,
                        'Joint states in a row with a stuck joint that make a detection',
                        integer_range=(1, 1000))
        stuck_speed = declare('stuck_speed', 1e-3,
                              'Measured speed below which a joint is not moving, rad/s',
                              floating_range=(1e-6, 1.0))
        command_speed = declare('command_speed', 2e-3,
                                'Commanded speed above which it should be moving, rad/s',
                                floating_range=(2e-6, 2.0))
        fresh_s = declare('command_fresh_s', 0.15,
                          'Longest gap between commands that still counts as a live stream, '
                          's; samples in a longer gap are ignored', floating_range=(0.01, 10.0))
        settle_s = declare('settle_s', 0.1,
                           'Samples are ignored for this long after a gap in the commands, s',
                           floating_range=(0.0, 10.0))
        self.arm_choice = arm_source.declare_arm_parameters(self, 'the arm parameter')
        self.commands = declare_command_parameters(self)
        self.detector_settings = {
            'ticks': ticks, 'stuck_speed': stuck_speed, 'command_speed': command_speed,
            'command_fresh_s': fresh_s, 'settle_s': settle_s} if detect else None
        self.joint_names: tuple[str, ...] = ()
        self.description = ''
        self.rejected_descriptions = 0
        self.detector = None
        if self.arm_choice.source == arm_source.FILE:
            self._use(load_arm_model(config_file(arm_file)))
        elif self.arm_choice.source == arm_source.PARAMETER:
            self._use(arm_source.description_arm(self.arm_choice.description, self.arm_choice,
                                                 None, source='parameter robot_description'))
            self.description = self.arm_choice.description
        self.latest_q = None
        self.locked: dict[str, float] = {}
        self.rejected = 0
        self.rejected_states = 0
        self.last_event = 'no lock reported'
        self.locked_pub = self.counting_publisher(JointState, topics.LOCKED_JOINTS.name,
                                                  PROFILES[topics.LOCKED_JOINTS])
        self.diag_pub = self.counting_publisher(DiagnosticArray, topics.DIAGNOSTICS.name,
                                                PROFILES[topics.DIAGNOSTICS],
                                                when_subscribed=True)
        self.create_subscription(String, topics.JOINT_LOCK.name, self.on_lock,
                                 PROFILES[topics.JOINT_LOCK])
        self.create_subscription(JointState, topics.JOINT_STATES.name, self.on_state,
                                 PROFILES[topics.JOINT_STATES])
        subscribe_commands(self, self.commands, self.on_command, self.on_forward_command)
        if self.arm_choice.source == arm_source.TOPIC:
            self.create_subscription(String, topics.ROBOT_DESCRIPTION.name,
                                     self.on_description, PROFILES[topics.ROBOT_DESCRIPTION])
        self.create_timer(1.0, self.on_diagnostics)
        self.publish_locked()

    def _use(self, arm) -> None:
        """
        Watch the joints of ``arm``.

        :raises ConfigError: command_joints is not a permutation of its joints, or the
            detection settings are invalid.
        """
        order = self.commands.order(arm.joint_names)
        try:
            detector = (LockDetector(arm.n_joints, **self.detector_settings)
                        if self.detector_settings is not None else None)
        except ValueError as exc:
            raise ConfigError('parameter command_speed', str(exc)) from None
        self.joint_names, self.command_order, self.detector = arm.joint_names, order, detector
        self.arm_values = arm_source.arm_values(arm, self.arm_choice.label())

    def on_description(self, msg: String) -> None:
        """Take the joints of the first valid ``robot_description``; keep them after."""
        if msg.data == self.description:
            return
        try:
            arm = arm_source.description_arm(msg.data, self.arm_choice, None,
                                             source=f'topic {topics.ROBOT_DESCRIPTION.name}')
            if self.joint_names and arm.joint_names != self.joint_names:
                raise ConfigError('joints', f'{list(arm.joint_names)} differ from the '
                                  f"watched arm's {list(self.joint_names)}")
            if not self.joint_names:
                self._use(arm)
        except ConfigError as exc:
            self.rejected_descriptions += 1
            self.get_logger().error(f'{topics.ROBOT_DESCRIPTION.name} rejected: {exc}')
            return
        self.description = msg.data
        self.get_logger().info(f'watching {arm.name} from {topics.ROBOT_DESCRIPTION.name}: '
                               f'{list(self.joint_names)}')

    def on_state(self, msg: JointState) -> None:
        """Keep the latest measured configuration, for the lock angles."""
        if not self.joint_names:
            return
        try:
            self.latest_q, measured = joint_positions(msg, self.joint_names)
        except MessageError as exc:
            self.rejected_states += 1
            self.get_logger().warning(f'joint state rejected: {exc}',
                                      throttle_duration_sec=1.0)
            return
        if self.detector is None or measured is None:
            return
        known = {self.joint_names.index(j) for j in self.locked}
        found = self.detector.update(measured, received_s=self._now_s(),
                                     stamp_s=_seconds(msg.header.stamp), ignore=known)
        for k in found:
            self.lock(self.joint_names[k], f'detected after {self.detector.ticks} joint '
                      'states with no motion')

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def on_forward_command(self, msg: Float64MultiArray) -> None:
        """Pass a Float64MultiArray command to the detection (it carries no stamp)."""
        if self.detector is None or not self.joint_names:
            return
        try:
            commanded = forward_velocity(msg, self.command_order)
        except MessageError:
            return
        self.detector.command(commanded, received_s=self._now_s())

    def on_command(self, msg: JointState) -> None:
        """Pass the commanded velocities to the detection (a bad command is no evidence)."""
        if not self.joint_names:
            return
        try:
            _, commanded = joint_positions(msg, self.joint_names, need_velocity=True)
        except MessageError:
            return
        if self.detector is not None:
            self.detector.command(commanded, received_s=self._now_s(),
                                  stamp_s=_seconds(msg.header.stamp))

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
        self.lock(name, 'reported on ' + topics.JOINT_LOCK.name)

    def lock(self, name: str, how: str) -> None:
        """Add ``name`` to the locked set with its latest angle and publish the set."""
        index = self.joint_names.index(name)
        angle = float(self.latest_q[index]) if self.latest_q is not None else float('nan')
        self.locked[name] = angle
        self.last_event = f'{name} locked at {angle:.6f} rad ({how})'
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
        values = {'locked_joints': list(self.locked),
                  'lock_angles_rad': list(self.locked.values()),
                  'rejected_reports': self.rejected,
                  'rejected_joint_states': self.rejected_states,
                  'rejected_robot_descriptions': self.rejected_descriptions,
                  'samples_ignored_stale_commands': (
                      self.detector.ignored if self.detector else 0),
                  'command_topic': self.commands.label()}
        message = self.last_event
        if self.joint_names:
            values.update(self.arm_values)
        else:
            message, level = arm_source.WAITING, DiagnosticStatus.WARN
            values['arm_source'] = self.arm_choice.label()
        self.diag_pub.publish(diagnostics(
            self.get_clock().now().to_msg(), NODE_NAME, NODE_NAME, level, message, values))


def main(args: list[str] | None = None) -> int:
    """Run the fault monitor."""
    return run_node(FaultMonitorNode, NODE_NAME, args)


if __name__ == '__main__':
    raise SystemExit(main())
