"""
Simulated arm node: integrates commanded joint velocities and publishes joint states.

A joint reported on ``fault/joint_lock`` freezes at its current angle (the simulated hardware
fault). The arm is the scenario's, or comes from a ``robot_description`` parameter or topic
(:mod:`~fault_tolerant_planner.nodes.arm_source`; the start configuration is the scenario's);
with the topic it publishes nothing until a description arrives, and a later one with other
joints is rejected. It takes ``joint_commands`` or a ros2_control Float64MultiArray velocity
command (:mod:`~fault_tolerant_planner.nodes.command_interface`), and with
``publish_robot_description`` it publishes the URDF it was built from (for a DH arm, its URDF
export), latched, for RViz and Foxglove.
"""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fault_tolerant_planner import topics
from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.core.scenario import load_scenario
from fault_tolerant_planner.nodes import arm_source
from fault_tolerant_planner.nodes.command_interface import (
    declare_command_parameters, forward_velocity, subscribe_commands)
from fault_tolerant_planner.nodes.conversions import (
    diagnostics, joint_positions, joint_state, MessageError)
from fault_tolerant_planner.nodes.node_support import PackageNode, run_node
from fault_tolerant_planner.nodes.qos import PROFILES
from fault_tolerant_planner.paths import config_file
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

NODE_NAME = 'sim_arm'


class SimArmNode(PackageNode):
    """Kinematic arm: q advances by the latest commanded velocity every integration step."""

    def __init__(self, **node_options) -> None:
        """
        Declare parameters, load the scenario's arm and start configuration, start timers.

        :param node_options: passed to :class:`rclpy.node.Node` (context, overrides, ...).
        """
        super().__init__(NODE_NAME, **node_options)
        declare = self.declare_checked
        scenario_file = declare('scenario', 'scenario_4_3.yaml',
                                'Scenario YAML (name in config/ or path): arm and start q')
        self.rate_hz = declare('rate_hz', 100.0, 'Integration and publish rate, Hz',
                               floating_range=(1.0, 2000.0))
        self.timeout_s = declare('command_timeout_s', 0.5,
                                 'Stop (zero velocity) if no command arrives for this long, s',
                                 floating_range=(0.01, 10.0), read_only=False)
        self.noise_std = declare('velocity_noise_std', 0.0,
                                 'Std. dev. of Gaussian noise on measured velocities, rad/s',
                                 floating_range=(0.0, 1.0))
        self.noise = np.random.default_rng(declare('noise_seed', 0,
                                                   'Seed of the measurement noise',
                                                   integer_range=(0, 2**31 - 1)))
        self.wait_for_subscribers = declare(
            'wait_for_subscribers', 0,
            'Publish joint_states only once this many subscriptions have matched',
            integer_range=(0, 100))
        publish_description = declare(
            'publish_robot_description', False,
            f'Publish the URDF of the arm on {topics.ROBOT_DESCRIPTION.name} (latched)')
        self.arm_choice = arm_source.declare_arm_parameters(self, "the scenario's arm file")
        self.commands = declare_command_parameters(self)
        if not scenario_file:
            raise ConfigError('parameter scenario', 'must name a scenario file')
        if publish_description and self.arm_choice.source == arm_source.TOPIC:
            raise ConfigError('parameter publish_robot_description', 'cannot be true with '
                              'arm_source topic (it would publish its own input)')
        self.scenario_path = config_file(scenario_file)
        scenario = load_scenario(self.scenario_path,
                                 check_task=self.arm_choice.source == arm_source.FILE)
        self.file_arm = scenario.arm
        self.joint_names: tuple[str, ...] = ()
        self.description = ''
        self.locked: set[int] = set()
        self.last_command_ns: int | None = None
        self.rejected = 0
        self.rejected_descriptions = 0
        text = ''
        if self.arm_choice.source == arm_source.FILE:
            self._use(scenario)
            text = (arm_source.arm_file_urdf(arm_source.scenario_arm_path(self.scenario_path),
                                             scenario.arm) if publish_description else '')
        elif self.arm_choice.source == arm_source.PARAMETER:
            self._use(self._scenario_of(self.arm_choice.description,
                                        'parameter robot_description'))
            text = self.description = self.arm_choice.description
        self.state_pub = self.counting_publisher(JointState, topics.JOINT_STATES.name,
                                                 PROFILES[topics.JOINT_STATES])
        self.diag_pub = self.counting_publisher(DiagnosticArray, topics.DIAGNOSTICS.name,
                                                PROFILES[topics.DIAGNOSTICS],
                                                when_subscribed=True)
        if publish_description:
            self.description_pub = self.counting_publisher(
                String, topics.ROBOT_DESCRIPTION.name, PROFILES[topics.ROBOT_DESCRIPTION])
            self.description_pub.publish(String(data=text))
        if self.arm_choice.source == arm_source.TOPIC:
            self.create_subscription(String, topics.ROBOT_DESCRIPTION.name,
                                     self.on_description, PROFILES[topics.ROBOT_DESCRIPTION])
        subscribe_commands(self, self.commands, self.on_command, self.on_forward_command)
        self.create_subscription(String, topics.JOINT_LOCK.name, self.on_lock,
                                 PROFILES[topics.JOINT_LOCK])
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.create_timer(1.0 / self.rate_hz, self.on_step)
        self.create_timer(1.0, self.on_diagnostics)
        self._last_step_ns = self.get_clock().now().nanoseconds

    def _scenario_of(self, text: str, source: str):
        arm = arm_source.description_arm(text, self.arm_choice, self.file_arm, source=source)
        return load_scenario(self.scenario_path, arm=arm, check_task=False)

    def _use(self, scenario) -> None:
        """
        Take the arm and start configuration of ``scenario``.

        :raises ConfigError: command_joints is not a permutation of the arm's joints.
        """
        self.command_order = self.commands.order(scenario.arm.joint_names)
        self.joint_names = scenario.arm.joint_names
        self.arm_values = arm_source.arm_values(scenario.arm, self.arm_choice.label())
        self.q = scenario.start_configuration.copy()
        self.velocity = np.zeros(len(self.joint_names))

    def on_description(self, msg: String) -> None:
        """Take the arm of the first valid ``robot_description``; keep its joints after."""
        if msg.data == self.description:
            return
        try:
            scenario = self._scenario_of(msg.data, f'topic {topics.ROBOT_DESCRIPTION.name}')
            if self.joint_names and scenario.arm.joint_names != self.joint_names:
                raise ConfigError('joints', f'{list(scenario.arm.joint_names)} differ from '
                                  f"the running arm's {list(self.joint_names)}")
        except ConfigError as exc:
            self.rejected_descriptions += 1
            self.get_logger().error(f'{topics.ROBOT_DESCRIPTION.name} rejected: {exc}')
            return
        if not self.joint_names:
            self._use(scenario)
            self.get_logger().info(f'arm {scenario.arm.name} from '
                                   f'{topics.ROBOT_DESCRIPTION.name}: {self.joint_names}')
        self.description = msg.data

    def on_set_parameters(self, parameters) -> SetParametersResult:
        """Take a run-time change of ``command_timeout_s`` (its range is checked by rclpy)."""
        for parameter in parameters:
            if parameter.name == 'command_timeout_s':
                self.timeout_s = float(parameter.value)
        return SetParametersResult(successful=True)

    def on_forward_command(self, msg: Float64MultiArray) -> None:
        """Take the commanded velocities of a Float64MultiArray (``command_joints`` order)."""
        if not self.joint_names:
            return
        try:
            self.velocity = forward_velocity(msg, self.command_order)
        except MessageError as exc:
            self.rejected += 1
            self.get_logger().warning(f'command rejected: {exc}', throttle_duration_sec=1.0)
            return
        self.last_command_ns = self.get_clock().now().nanoseconds

    def on_command(self, msg: JointState) -> None:
        """Take the commanded velocities (matched by joint name)."""
        if not self.joint_names:
            return
        try:
            _, velocity = joint_positions(msg, self.joint_names, need_velocity=True)
        except MessageError as exc:
            self.rejected += 1
            self.get_logger().warning(f'command rejected: {exc}', throttle_duration_sec=1.0)
            return
        self.velocity = velocity
        self.last_command_ns = self.get_clock().now().nanoseconds

    def on_lock(self, msg: String) -> None:
        """Freeze the named joint at its current angle."""
        name = msg.data.strip()
        if name not in self.joint_names:
            self.get_logger().warning(f'lock of unknown joint {name!r} ignored',
                                      throttle_duration_sec=1.0)
            return
        index = self.joint_names.index(name)
        if index not in self.locked:
            self.locked.add(index)
            self.get_logger().info(f'{name} locked at {self.q[index]:.6f} rad')

    def on_step(self) -> None:
        """Integrate over the elapsed time and publish the joint states."""
        now = self.get_clock().now().nanoseconds
        dt = (now - self._last_step_ns) * 1e-9
        self._last_step_ns = now
        if not self.joint_names:
            return
        stale = (self.last_command_ns is None
                 or (now - self.last_command_ns) * 1e-9 > self.timeout_s)
        velocity = np.zeros_like(self.velocity) if stale else self.velocity.copy()
        velocity[list(self.locked)] = 0.0
        self.q = self.q + velocity * dt
        if self.wait_for_subscribers:
            if self.state_pub.get_subscription_count() < self.wait_for_subscribers:
                return
            self.wait_for_subscribers = 0
        measured = velocity + (self.noise.normal(0.0, self.noise_std, velocity.shape)
                               if self.noise_std > 0 else 0.0)
        self.state_pub.publish(joint_state(self.joint_names, self.q, measured,
                                           self.get_clock().now().to_msg()))

    def on_diagnostics(self) -> None:
        """Report locked joints and rejected commands."""
        locked = [self.joint_names[k] for k in sorted(self.locked)]
        level = DiagnosticStatus.WARN if locked else DiagnosticStatus.OK
        values = {'locked_joints': locked, 'rejected_commands': self.rejected,
                  'rejected_robot_descriptions': self.rejected_descriptions,
                  'command_topic': self.commands.label()}
        if self.joint_names:
            message = f'locked: {locked}' if locked else 'all joints healthy'
            values.update(self.arm_values)
        else:
            message, level = arm_source.WAITING, DiagnosticStatus.WARN
            values['arm_source'] = self.arm_choice.label()
        self.diag_pub.publish(diagnostics(
            self.get_clock().now().to_msg(), NODE_NAME, NODE_NAME, level, message, values))


def main(args: list[str] | None = None) -> int:
    """Run the simulated arm."""
    return run_node(SimArmNode, NODE_NAME, args)


if __name__ == '__main__':
    raise SystemExit(main())
