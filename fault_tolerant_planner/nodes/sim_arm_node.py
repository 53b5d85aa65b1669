"""Simulated arm node: integrates commanded joint velocities and publishes joint states.

A joint reported on ``fault/joint_lock`` freezes at its current angle (the simulated hardware
fault).
"""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from fault_tolerant_planner import topics
from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.core.scenario import load_scenario
from fault_tolerant_planner.nodes.conversions import (
    diagnostics, joint_positions, joint_state, MessageError)
from fault_tolerant_planner.nodes.node_support import PackageNode, run_node
from fault_tolerant_planner.nodes.qos import PROFILES
from fault_tolerant_planner.paths import config_file

NODE_NAME = 'sim_arm'


class SimArmNode(PackageNode):
    """Kinematic arm: q advances by the latest commanded velocity every integration step."""

    def __init__(self, **node_options) -> None:
        """Declare parameters, load the scenario's arm and start configuration, start timers.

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
        if not scenario_file:
            raise ConfigError('parameter scenario', 'must name a scenario file')
        scenario = load_scenario(config_file(scenario_file))
        self.joint_names = scenario.arm.joint_names
        self.q = scenario.start_configuration.copy()
        self.velocity = np.zeros(len(self.joint_names))
        self.locked: set[int] = set()
        self.last_command_ns: int | None = None
        self.rejected = 0
        self.state_pub = self.counting_publisher(JointState, topics.JOINT_STATES.name,
                                                 PROFILES[topics.JOINT_STATES])
        self.diag_pub = self.counting_publisher(DiagnosticArray, topics.DIAGNOSTICS.name,
                                                PROFILES[topics.DIAGNOSTICS],
                                                when_subscribed=True)
        self.create_subscription(JointState, topics.JOINT_COMMANDS.name, self.on_command,
                                 PROFILES[topics.JOINT_COMMANDS])
        self.create_subscription(String, topics.JOINT_LOCK.name, self.on_lock,
                                 PROFILES[topics.JOINT_LOCK])
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.create_timer(1.0 / self.rate_hz, self.on_step)
        self.create_timer(1.0, self.on_diagnostics)
        self._last_step_ns = self.get_clock().now().nanoseconds

    def on_set_parameters(self, parameters) -> SetParametersResult:
        """Take a run-time change of ``command_timeout_s`` (its range is checked by rclpy)."""
        for parameter in parameters:
            if parameter.name == 'command_timeout_s':
                self.timeout_s = float(parameter.value)
        return SetParametersResult(successful=True)

    def on_command(self, msg: JointState) -> None:
        """Take the commanded velocities (matched by joint name)."""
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
        self.diag_pub.publish(diagnostics(
            self.get_clock().now().to_msg(), NODE_NAME, NODE_NAME, level,
            f'locked: {locked}' if locked else 'all joints healthy',
            {'locked_joints': locked, 'rejected_commands': self.rejected}))


def main(args: list[str] | None = None) -> int:
    """Run the simulated arm."""
    return run_node(SimArmNode, NODE_NAME, args)


if __name__ == '__main__':
    raise SystemExit(main())
