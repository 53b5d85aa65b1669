"""
What the planner node publishes: each tick's command and reports, its status and diagnostics.

:class:`PlannerOutputs` holds the planner's publishers (topics and QoS from
:mod:`~fault_tolerant_planner.topics` and :mod:`~fault_tolerant_planner.nodes.qos`) and turns a
:class:`~fault_tolerant_planner.core.online_planner.Command` into messages;
:func:`diagnostic_summary` decides the level and message of the planner's diagnostics.
"""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fault_tolerant_planner import topics
from fault_tolerant_planner.core.online_planner import Mode
from fault_tolerant_planner.core.task_sequence import TaskState
from fault_tolerant_planner.nodes.command_interface import CommandChoice, forward_message
from fault_tolerant_planner.nodes.conversions import (
    joint_state, point_stamped, task_time)
from fault_tolerant_planner.nodes.qos import PROFILES
from geometry_msgs.msg import PointStamped
import numpy as np
from sensor_msgs.msg import JointState, TimeReference
from std_msgs.msg import Float64, Float64MultiArray

LEVELS = {Mode.INFEASIBLE: DiagnosticStatus.ERROR, Mode.STALE: DiagnosticStatus.ERROR,
          Mode.DAMPED: DiagnosticStatus.WARN}
"""Diagnostic level of a mode (others are OK)."""

ATTENTION = (TaskState.REJECTED, TaskState.STOPPED)
"""Task states reported at WARN (a goal refused, a task stopped)."""


class PlannerOutputs:
    """The planner's publishers: commands, per-tick reports, the jump, status, diagnostics."""

    def __init__(self, node, commands: CommandChoice, frame_id: str) -> None:
        """
        Create the publishers on ``node`` (a :class:`~.node_support.PackageNode`: counted).

        :param commands: which command topics (``joint_commands``, a forward controller's).
        :param frame_id: frame of the end-effector points.
        """
        publisher = node.counting_publisher
        self.frame_id = frame_id
        self.command_pub = (publisher(JointState, topics.JOINT_COMMANDS.name,
                                      PROFILES[topics.JOINT_COMMANDS])
                            if commands.joint_state else None)
        self.forward_pub = (publisher(Float64MultiArray, commands.topic,
                                      PROFILES[topics.FORWARD_COMMANDS])
                            if commands.forward else None)
        self.desired_pub = publisher(PointStamped, topics.DESIRED_POSITION.name,
                                     PROFILES[topics.DESIRED_POSITION])
        self.actual_pub = publisher(PointStamped, topics.ACTUAL_POSITION.name,
                                    PROFILES[topics.ACTUAL_POSITION])
        self.c_pub = publisher(Float64, topics.COEFFICIENT.name, PROFILES[topics.COEFFICIENT])
        self.time_pub = publisher(TimeReference, topics.TASK_TIME.name,
                                  PROFILES[topics.TASK_TIME])
        self.jump_pub = publisher(JointState, topics.VELOCITY_JUMP.name,
                                  PROFILES[topics.VELOCITY_JUMP])
        self.status_pub = publisher(DiagnosticStatus, topics.STATUS.name,
                                    PROFILES[topics.STATUS])
        self.diag_pub = publisher(DiagnosticArray, topics.DIAGNOSTICS.name,
                                  PROFILES[topics.DIAGNOSTICS], when_subscribed=True)

    def matched(self, *, every_report: bool) -> int:
        """
        Return the subscriptions matched by the command publishers, summed.

        :param every_report: return 0 while a topic published each tick (task time, desired
            and actual position, c) has no subscription: each publisher matches a subscriber
            (a recorder) on its own, a little apart in time.
        """
        reports = (self.time_pub, self.desired_pub, self.actual_pub, self.c_pub)
        if every_report and any(p.get_subscription_count() == 0 for p in reports):
            return 0
        return sum(pub.get_subscription_count() for pub in (self.command_pub, self.forward_pub)
                   if pub is not None)

    def publish_tick(self, command, stamp, measured_stamp, joint_names: tuple[str, ...],
                     command_order) -> None:
        """
        Publish one tick: the command on each command topic, task time, positions, c, jump.

        :param command: the tick's :class:`~fault_tolerant_planner.core.online_planner.Command`.
        :param stamp: the tick's time (``builtin_interfaces/Time``).
        :param measured_stamp: the joint state's stamp: the actual position is stamped with
            it, so desired(t) and actual(t) compare at the same instant.
        :param command_order: index of each forward-controller joint in ``joint_names``.
        """
        if self.command_pub is not None:
            self.command_pub.publish(joint_state(joint_names, command.position,
                                                 command.velocity, stamp))
        if self.forward_pub is not None:
            self.forward_pub.publish(forward_message(command.velocity, command_order))
        self.time_pub.publish(task_time(stamp, command.time, command.mode))
        self.desired_pub.publish(point_stamped(command.desired_position, stamp, self.frame_id))
        self.actual_pub.publish(point_stamped(command.actual_position, measured_stamp,
                                              self.frame_id))
        self.c_pub.publish(Float64(data=command.c))
        if command.jump is not None:
            self.jump_pub.publish(joint_state(joint_names, np.zeros(len(command.jump)),
                                              command.jump, stamp))


def status_level(state: str, compensation_warning: str) -> bytes:
    """Level of ``planner/status``: WARN without compensation or for a refused goal."""
    if compensation_warning or state in ATTENTION:
        return DiagnosticStatus.WARN
    return DiagnosticStatus.OK


def diagnostic_summary(state: str, reason: str, last, rejected: dict[str, int],
                       compensation_warning: str) -> tuple[bytes, str, dict]:
    """
    Return the level, message and extra values of the planner's diagnostics.

    :param last: the last published command (None before the first).
    :param rejected: messages rejected so far, by kind (``goals``, ``joint_states``,
        ``locked_joints``, ``robot_descriptions``).
    """
    level, message, values = DiagnosticStatus.OK, f'{state}: {reason}', {}
    if last is not None:
        values.update({'limit_scale': last.scale, 'sigma_min_m_per_rad': last.sigma_min,
                       'mode_reason': last.reason})
        level = LEVELS.get(last.mode, DiagnosticStatus.OK)
        message = last.mode + (f': {last.reason}' if last.reason else '')
        if last.scale < 1.0:
            level = max(level, DiagnosticStatus.WARN)
    if state in ATTENTION:
        level = max(level, DiagnosticStatus.WARN)
        message = f'{state}: {reason}'
    values.update({'rejected_goals': rejected['goals'],
                   'rejected_joint_states': rejected['joint_states'],
                   'rejected_locked_sets': rejected['locked_joints'],
                   'rejected_robot_descriptions': rejected['robot_descriptions']})
    if any(rejected.values()) or compensation_warning:
        level = max(level, DiagnosticStatus.WARN)
    if compensation_warning:
        message += f'; {compensation_warning}'
    return level, message, values
