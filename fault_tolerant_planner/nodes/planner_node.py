"""Planner node: compensated joint-velocity commands at a fixed rate.

Commands are computed from the measured configuration; the planner switches to the reduced
Jacobian when the fault monitor reports a lock.
"""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PointStamped
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from fault_tolerant_planner.core.coefficient_file import load_coefficient_file
from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.core.feedback import DEFAULT_GAIN
from fault_tolerant_planner.core.online_planner import DAMPED, INFEASIBLE, OnlinePlanner, STALE
from fault_tolerant_planner.core.scenario import load_scenario
from fault_tolerant_planner.nodes.conversions import (
    diagnostics, joint_positions, joint_state, MessageError, point_stamped)
from fault_tolerant_planner.nodes.node_support import counting_publisher, declare, run_node
from fault_tolerant_planner.nodes.qos import (
    LATCHED, STREAM, TOPIC_ACTUAL, TOPIC_COEFFICIENT, TOPIC_COMMANDS, TOPIC_DESIRED,
    TOPIC_DIAGNOSTICS, TOPIC_JUMP, TOPIC_LOCKED, TOPIC_STATES)
from fault_tolerant_planner.paths import config_file


class PlannerNode(Node):
    """Thin ROS shell over :class:`~fault_tolerant_planner.core.online_planner.OnlinePlanner`."""

    def __init__(self, **node_options) -> None:
        """Declare parameters, load scenario and c_k(t), connect topics; wait for the arm.

        :param node_options: passed to :class:`rclpy.node.Node` (context, overrides, ...).
        """
        super().__init__('planner', **node_options)
        scenario_file = declare(self, 'scenario', 'scenario_4_3.yaml',
                                'Scenario YAML (name in config/ or path): arm, start, path')
        ck_file = declare(self, 'coefficient_file', '',
                          'c_k(t) file from `ftplanner precompute`; empty: constant c')
        c_constant = declare(self, 'c_constant', 0.0,
                             'Constant c used without a c_k(t) file, rad^2/(m^3 s)',
                             floating_range=(-1.0, 1.0))
        self.rate_hz = declare(self, 'rate_hz', 20.0, 'Command rate, Hz',
                               floating_range=(1.0, 1000.0))
        self.frame_id = declare(self, 'frame_id', 'base', 'Frame of the end-effector points')
        feedback_gain = declare(
            self, 'feedback_gain', DEFAULT_GAIN,
            'K of the task-space feedback xd_d + K (x_d - x), 1/s; 0: open loop as the paper',
            floating_range=(0.0, 20.0))
        self.state_timeout_s = declare(
            self, 'state_timeout_s', 0.2,
            'Hold zero velocity if no valid joint state arrived for this long, s',
            floating_range=(0.01, 10.0))
        if not scenario_file:
            raise ConfigError('parameter scenario', 'must name a scenario file')
        scenario = load_scenario(config_file(scenario_file))
        path = scenario.path()
        if abs(self.rate_hz * scenario.control_interval - 1.0) > 1e-9:
            self.get_logger().warning(
                f"rate_hz {self.rate_hz} differs from the scenario's control interval "
                f'{scenario.control_interval} s that c_k(t) was made for')
        if ck_file:
            ck = load_coefficient_file(config_file(ck_file), scenario=scenario)
            coefficient, self.c_source = ck.function, f'c_k(t) from {ck_file}'
        else:
            coefficient = (lambda t: c_constant)
            self.c_source = f'constant c = {c_constant}'
        self.joint_names = scenario.arm.joint_names
        try:
            self.planner = OnlinePlanner(scenario.arm, path, coefficient,
                                         period_s=1.0 / self.rate_hz,
                                         feedback_gain=feedback_gain)
        except ValueError as exc:
            raise ConfigError('parameter feedback_gain', str(exc)) from None
        self.q = None
        self.q_stamp = None
        self.q_received_ns = None
        self.rejected = {'joint_states': 0, 'locked_joints': 0}
        self.tick = 0
        self.last = None
        self.last_mode = None
        self.last_jump = None
        self.command_pub = counting_publisher(self, JointState, TOPIC_COMMANDS, STREAM)
        self.desired_pub = counting_publisher(self, PointStamped, TOPIC_DESIRED, 10)
        self.actual_pub = counting_publisher(self, PointStamped, TOPIC_ACTUAL, 10)
        self.c_pub = counting_publisher(self, Float64, TOPIC_COEFFICIENT, 10)
        self.jump_pub = counting_publisher(self, JointState, TOPIC_JUMP, LATCHED)
        self.diag_pub = counting_publisher(self, DiagnosticArray, TOPIC_DIAGNOSTICS, 10,
                                           when_subscribed=True)
        self.create_subscription(JointState, TOPIC_STATES, self.on_state, STREAM)
        self.create_subscription(JointState, TOPIC_LOCKED, self.on_locked, LATCHED)
        self.create_timer(1.0 / self.rate_hz, self.on_tick)
        self.create_timer(1.0, self.on_diagnostics)
        self.get_logger().info(f'planning {scenario.name} at {self.rate_hz} Hz with '
                               f'{self.c_source}; waiting for {TOPIC_STATES}')

    def on_state(self, msg: JointState) -> None:
        """Keep the latest measured configuration."""
        try:
            self.q, _ = joint_positions(msg, self.joint_names)
        except MessageError as exc:
            self.rejected['joint_states'] += 1
            self.get_logger().warning(f'joint state rejected: {exc}',
                                      throttle_duration_sec=1.0)
            return
        self.q_stamp = msg.header.stamp
        self.q_received_ns = self.get_clock().now().nanoseconds

    def _measurement_age_s(self, now) -> float:
        """Age of the latest joint state, s.

        From its stamp, or from its receive time where the stamp is unset or implausible
        (zero, in the future, or older than the stale timeout).
        """
        stamped_ns = self.q_stamp.sec * 10**9 + self.q_stamp.nanosec
        age_s = (now.nanoseconds - stamped_ns) * 1e-9
        if stamped_ns == 0 or not 0.0 <= age_s <= self.state_timeout_s:
            age_s = (now.nanoseconds - self.q_received_ns) * 1e-9
        return age_s

    def on_locked(self, msg: JointState) -> None:
        """Switch to the reduced Jacobian of the reported locked set from the next tick."""
        unknown = [n for n in msg.name if n not in self.joint_names]
        if unknown or len(set(msg.name)) != len(msg.name):
            self.rejected['locked_joints'] += 1
            self.get_logger().error(f'locked set {list(msg.name)} ignored: unknown or '
                                    'duplicate joints', throttle_duration_sec=1.0)
            return
        if self.planner.set_locked({self.joint_names.index(n) for n in msg.name}):
            self.get_logger().warning(f'locked joints {list(msg.name)}: reduced Jacobian '
                                      f'from tick {self.tick}')

    def on_tick(self) -> None:
        """Compute and publish one command (nothing until the first joint state)."""
        if self.q is None:
            return
        now = self.get_clock().now()
        age_s = (now.nanoseconds - self.q_received_ns) * 1e-9
        if age_s > self.state_timeout_s:
            # Stale: hold still, task time pauses; it resumes with the next valid state.
            command = self.planner.hold(self.tick, self.q, f'no valid joint state for '
                                        f'{age_s:.2f} s (timeout {self.state_timeout_s} s)')
            self.get_logger().warning(command.reason, throttle_duration_sec=1.0)
        else:
            command = self.planner.step(self.tick, self.q,
                                        measurement_age_s=self._measurement_age_s(now))
            self.tick += 1
        if command.mode != self.last_mode:
            detail = f': {command.reason}' if command.reason else ''
            self.get_logger().info(f'mode {command.mode}{detail}')
            self.last_mode = command.mode
        stamp = now.to_msg()
        self.command_pub.publish(joint_state(self.joint_names, command.position,
                                             command.velocity, stamp))
        self.desired_pub.publish(point_stamped(command.desired_position, stamp, self.frame_id))
        # Stamped with the measurement's time: desired(t) vs actual(t) at the same instant.
        self.actual_pub.publish(point_stamped(command.actual_position, self.q_stamp,
                                              self.frame_id))
        self.c_pub.publish(Float64(data=command.c))
        if command.jump is not None:
            self.last_jump = command
            self.jump_pub.publish(joint_state(self.joint_names, np.zeros(len(command.jump)),
                                              command.jump, stamp))
            self.get_logger().warning(
                f'switch at t = {command.time:.3f} s: jump {np.linalg.norm(command.jump):.4e}'
                ' rad/s')
            self.on_diagnostics()
        self.last = command

    def on_diagnostics(self) -> None:
        """Report mode, c in use and the jump seen at the last switch."""
        if self.last is None:
            values = {'mode': 'waiting for joint_states'}
            level, message = DiagnosticStatus.WARN, 'waiting for joint_states'
        else:
            values = {'mode': self.last.mode, 'task_time_s': self.last.time,
                      'c': self.last.c, 'c_source': self.c_source,
                      'locked_joints': [self.joint_names[k] for k in self.last.locked],
                      'limit_scale': self.last.scale, 'sigma_min_m_per_rad':
                      self.last.sigma_min, 'reason': self.last.reason,
                      'rejected_joint_states': self.rejected['joint_states'],
                      'rejected_locked_sets': self.rejected['locked_joints']}
            level = {INFEASIBLE: DiagnosticStatus.ERROR, STALE: DiagnosticStatus.ERROR,
                     DAMPED: DiagnosticStatus.WARN}.get(self.last.mode, DiagnosticStatus.OK)
            if self.last.scale < 1.0 or any(self.rejected.values()):
                level = max(level, DiagnosticStatus.WARN)
            message = self.last.mode + (f': {self.last.reason}' if self.last.reason else '')
        if self.last_jump is not None:
            values['jump_time_s'] = self.last_jump.time
            values['jump_norm_rad_s'] = float(np.linalg.norm(self.last_jump.jump))
            values['jump_rad_s'] = self.last_jump.jump
        self.diag_pub.publish(diagnostics(self.get_clock().now().to_msg(), 'planner',
                                          'planner', level, message, values))


def main(args: list[str] | None = None) -> int:
    """Run the planner."""
    return run_node(PlannerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
