"""
Planner node: compensated joint-velocity commands at a fixed rate.

Commands are computed from the measured configuration; the planner switches to the reduced
Jacobian when the fault monitor reports a lock. The task starts on ``planner/start``
(``std_srvs/srv/Trigger``) or at once with ``autostart``, once ``wait_for_subscribers``
subscriptions of ``joint_commands`` have matched (the arm, the fault monitor, the recorder:
so that a recording holds the task from its first command). Until then the planner publishes
nothing; after the task it commands zero velocity. Its state is latched on ``planner/status``.

The arm is the scenario's, or comes from a ``robot_description`` parameter or topic
(:mod:`~fault_tolerant_planner.nodes.arm_source`). With the topic, no task starts before a
description has arrived (``planner/start`` says so, the status reads "waiting for
robot_description"); a description that does not make a valid arm for the scenario is rejected
with one line and the planner keeps waiting. Once the task is started (``planner/start`` or
``autostart``), a different description is rejected: a task keeps the arm it started with.
The commands go to ``joint_commands``, to a ros2_control ``JointGroupVelocityController``, or
both (:mod:`~fault_tolerant_planner.nodes.command_interface`).

Tasks at run time (:mod:`~fault_tolerant_planner.core.task_sequence`): a goal on
``planner/goal`` (a tip position) or ``planner/path`` (waypoints, orientations ignored), in
``frame_id``, is planned from the measured configuration in a worker thread
(:func:`~fault_tolerant_planner.core.goal_planning.plan_goal`: the path timed by
``max_tip_speed``/``max_tip_accel``, c(t) for a lock of ``lock_candidates``, verified), while
the control timer keeps its rate: it holds the arm still while a goal is planned. A goal during
a task first brings the motion to rest within the joint acceleration limits. With joints
locked, goals are planned on the reduced arm; with fewer than 3 healthy joints they are
refused. The scenario's task stays the first task (``planner/start``, ``autostart``).
"""

from fault_tolerant_planner import topics
from fault_tolerant_planner.core import rate_kernel
from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.core.kinematics import forward_kinematics
from fault_tolerant_planner.core.online_planner import OnlinePlanner
from fault_tolerant_planner.core.scenario import load_scenario, Scenario
from fault_tolerant_planner.core.task_sequence import TaskSequencer, TaskState
from fault_tolerant_planner.nodes import arm_source
from fault_tolerant_planner.nodes.command_interface import declare_command_parameters
from fault_tolerant_planner.nodes.conversions import (
    diagnostics, joint_positions, MessageError, status)
from fault_tolerant_planner.nodes.goal_input import (
    declare_goal_parameters, goal_of_path, goal_of_point, goal_planner, goal_values, GoalError)
from fault_tolerant_planner.nodes.node_support import PackageNode, run_node
from fault_tolerant_planner.nodes.planner_parameters import (
    compensation_of, declare_planner_parameters, runtime_change_refused, RUNTIME_PARAMETERS)
from fault_tolerant_planner.nodes.planner_reports import (
    diagnostic_summary, PlannerOutputs, status_level)
from fault_tolerant_planner.nodes.qos import PROFILES
from fault_tolerant_planner.paths import config_file
from geometry_msgs.msg import PointStamped
from nav_msgs.msg import Path
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

NODE_NAME = 'planner'
IDLE, MOVING, DONE = TaskState.IDLE, TaskState.MOVING, TaskState.DONE
"""States of the task on ``planner/status`` (all of them: :class:`TaskState`)."""

WARM_UP_STEP = np.array([0.05, 0.0, 0.0])
"""The goal planned (and dropped) at start, from the scenario's start tip position, m."""


class PlannerNode(PackageNode):
    """Thin ROS shell over :class:`~fault_tolerant_planner.core.online_planner.OnlinePlanner`."""

    def __init__(self, **node_options) -> None:
        """
        Declare parameters, load scenario and c_k(t), connect topics; wait for the arm.

        :param node_options: passed to :class:`rclpy.node.Node` (context, overrides, ...).
        """
        super().__init__(NODE_NAME, **node_options)
        self.settings = settings = declare_planner_parameters(self)
        self.arm_choice = arm_source.declare_arm_parameters(self, "the scenario's arm file")
        self.commands = declare_command_parameters(self)
        if not settings.scenario:
            raise ConfigError('parameter scenario', 'must name a scenario file')
        self.scenario_path = config_file(settings.scenario)
        scenario = load_scenario(self.scenario_path,
                                 check_task=self.arm_choice.source == arm_source.FILE)
        self.file_arm = scenario.arm
        self.task_name = scenario.name
        self.goal_settings = declare_goal_parameters(self, scenario.lock_joint)
        self.threshold = scenario.position_threshold
        self.sequencer: TaskSequencer | None = None
        self.goal_rejection = ''
        if abs(self.settings.rate_hz * scenario.control_interval - 1.0) > 1e-9:
            self.get_logger().warning(
                f"rate_hz {self.settings.rate_hz} differs from the scenario's control interval "
                f'{scenario.control_interval} s that c_k(t) was made for')
        self.planner = None
        self.joint_names: tuple[str, ...] = ()
        self.description = ''
        self.pending_locked = None
        self.c_source, self.compensation_warning = '', ''
        if self.arm_choice.source == arm_source.FILE:
            self._use(scenario)
        elif self.arm_choice.source == arm_source.PARAMETER:
            self._use(self._scenario_of(self.arm_choice.description,
                                        'parameter robot_description'))
            self.description = self.arm_choice.description
        self.q = None
        self.q_stamp = None
        self.q_received_ns = None
        self.rejected = {'joint_states': 0, 'locked_joints': 0, 'robot_descriptions': 0,
                         'goals': 0}
        self.state = IDLE
        self.state_reason = ('waiting for the first joint state' if self.planner is not None
                             else arm_source.WAITING)
        self.start_requested = self.settings.autostart
        self.tick = 0
        self.last = None
        self.last_mode = None
        self.last_jump = None
        self.outputs = PlannerOutputs(self, self.commands, self.settings.frame_id)
        self.create_subscription(JointState, topics.JOINT_STATES.name, self.on_state,
                                 PROFILES[topics.JOINT_STATES])
        self.create_subscription(JointState, topics.LOCKED_JOINTS.name, self.on_locked,
                                 PROFILES[topics.LOCKED_JOINTS])
        if self.arm_choice.source == arm_source.TOPIC:
            self.create_subscription(String, topics.ROBOT_DESCRIPTION.name,
                                     self.on_description, PROFILES[topics.ROBOT_DESCRIPTION])
        self.create_subscription(PointStamped, topics.GOAL.name, self.on_goal,
                                 PROFILES[topics.GOAL])
        self.create_subscription(Path, topics.GOAL_PATH.name, self.on_path,
                                 PROFILES[topics.GOAL_PATH])
        self.create_service(Trigger, topics.START_SERVICE, self.on_start)
        self.get_logger().debug(f'kernels ready in {rate_kernel.warm_up():.3f} s')
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.create_timer(self.settings.period_s, self.on_tick)
        self.create_timer(1.0, self.on_diagnostics)
        self.publish_status()
        if self.planner is None:
            self.get_logger().info(f'planning {scenario.name} at {self.settings.rate_hz} Hz: '
                                   f'{arm_source.WAITING}')
        else:
            self._log_plan()

    def _log_plan(self) -> None:
        self.get_logger().info(
            f'planning {self.task_name} at {self.settings.rate_hz} Hz with {self.c_source} for '
            f'{self.arm_choice.label()} arm {self.arm_values["arm"]} '
            f'({len(self.joint_names)} joints, tip {self.arm_values["tip_link"]}), commands on '
            f'{self.commands.label()}; '
            + ('starts at the first joint state' if self.settings.autostart else
               f'waiting for {topics.JOINT_STATES.name} and a call of {topics.START_SERVICE}'))
        if self.compensation_warning:
            self.get_logger().warning(self.compensation_warning)

    def _scenario_of(self, text: str, source: str) -> Scenario:
        """
        Return the scenario with the arm of a URDF description (see :mod:`arm_source`).

        :raises ConfigError: the description makes no valid arm for the scenario.
        """
        arm = arm_source.description_arm(text, self.arm_choice, self.file_arm, source=source)
        return load_scenario(self.scenario_path, arm=arm)

    def _use(self, scenario: Scenario) -> None:
        """
        Plan ``scenario`` (its arm, c_k(t), command order); nothing changes on an error.

        :raises ConfigError: c_k(t) made for another arm or path, command_joints not a
            permutation of the arm's joints, an invalid feedback gain.
        """
        compensation = compensation_of(self.settings, scenario)
        order = self.commands.order(scenario.arm.joint_names)
        plan = goal_planner(scenario.arm, self.goal_settings, dt=self.settings.period_s,
                            threshold=self.threshold)
        try:
            planner = OnlinePlanner(scenario.arm, scenario.path(), compensation.function,
                                    period_s=self.settings.period_s,
                                    feedback_gain=self.settings.feedback_gain)
        except ValueError as exc:
            raise ConfigError('parameter feedback_gain', str(exc)) from None
        self.planner, self.command_order = planner, order
        if self.sequencer is not None:
            self.sequencer.close()
        self.sequencer = TaskSequencer(scenario.arm, period_s=self.settings.period_s, plan=plan,
                                       make_planner=self._task_planner)
        start = scenario.start_configuration
        self.sequencer.warm_up(start, forward_kinematics(scenario.arm, start) + WARM_UP_STEP)
        self.c_source, self.compensation_warning = compensation.source, compensation.warning
        self.joint_names = scenario.arm.joint_names
        self.arm_values = arm_source.arm_values(scenario.arm, self.arm_choice.label())
        self.q = None

    def _task_planner(self, path, c_of_t) -> OnlinePlanner:
        """Return the tick planner of a goal's plan (the full arm; locked set set later)."""
        return OnlinePlanner(self.sequencer.model, path, c_of_t, period_s=self.settings.period_s,
                             feedback_gain=self.settings.feedback_gain)

    def on_goal(self, msg: PointStamped) -> None:
        """Take a goal from ``planner/goal``."""
        self._take_goal(lambda: goal_of_point(msg, self.settings.frame_id))

    def on_path(self, msg: Path) -> None:
        """Take waypoints from ``planner/path`` (the orientations are ignored)."""
        self._take_goal(lambda: goal_of_path(msg, self.settings.frame_id))

    def _take_goal(self, convert) -> None:
        """Plan a goal, or reject it with one line (the status says why)."""
        if self.sequencer is None:
            self._reject_goal(f'goal rejected: {arm_source.WAITING}')
            return
        try:
            goal = convert()
        except GoalError as exc:
            self._reject_goal(str(exc))
            return
        previous = self.sequencer.state
        self.goal_rejection = ''
        if goal.kind == 'path':
            self.get_logger().info(f'{topics.GOAL_PATH.name}: {len(goal.points)} waypoints; '
                                   'the orientations of the poses are ignored')
        if self.sequencer.submit(goal, self.q):
            self.get_logger().info(f'goal {goal.label()} accepted ({previous} -> '
                                   f'{self.sequencer.state}): {self.sequencer.reason}')
        else:
            self.rejected['goals'] += 1
            self.get_logger().error(self.sequencer.reason)
        self._sync_state(force=True)

    def _reject_goal(self, reason: str) -> None:
        self.rejected['goals'] += 1
        self.goal_rejection = reason
        self.get_logger().error(reason)
        if self.sequencer is not None:
            self.sequencer.reject(reason)
            self._sync_state(force=True)
        else:
            self.publish_status()

    def _sync_state(self, force: bool = False) -> None:
        """Take the sequencer's state; publish the status when it changed (or ``force``)."""
        sequencer = self.sequencer
        if force or sequencer.state != self.state:
            if sequencer.state != self.state:
                self.get_logger().info(f'task {sequencer.state}: {sequencer.reason}')
            self.state, self.state_reason = sequencer.state, sequencer.reason
            self.publish_status()

    def destroy_node(self) -> None:
        """Stop the planning thread, then destroy the node."""
        if self.sequencer is not None:
            self.sequencer.close()
        super().destroy_node()

    def on_description(self, msg: String) -> None:
        """Take the arm of a ``robot_description``; refuse a change once the task started."""
        if msg.data == self.description:
            return
        if self.planner is not None and (self.state != IDLE or self.start_requested):
            self.rejected['robot_descriptions'] += 1
            self.get_logger().error(
                f'{topics.ROBOT_DESCRIPTION.name} changed while the task is {self.state}: '
                'rejected; the task keeps the arm it started with')
            return
        try:
            self._use(self._scenario_of(msg.data, f'topic {topics.ROBOT_DESCRIPTION.name}'))
        except ConfigError as exc:
            self.rejected['robot_descriptions'] += 1
            self.get_logger().error(f'{topics.ROBOT_DESCRIPTION.name} rejected: {exc}')
            return
        self.description = msg.data
        self.state_reason = 'waiting for the first joint state'
        self._log_plan()
        if self.pending_locked is not None:
            self.on_locked(self.pending_locked)
        self.publish_status()

    def on_set_parameters(self, parameters) -> SetParametersResult:
        """Accept a run-time change of ``feedback_gain`` or ``state_timeout_s`` if valid."""
        refused = runtime_change_refused(self.settings, parameters)
        if refused:
            return SetParametersResult(successful=False, reason=refused)
        for parameter in parameters:
            if parameter.name == 'feedback_gain':
                self.settings.feedback_gain = float(parameter.value)
                if self.planner is not None:
                    self.planner.feedback_gain = self.settings.feedback_gain
                if self.sequencer is not None and self.sequencer.planner is not None:
                    self.sequencer.planner.feedback_gain = self.settings.feedback_gain
            elif parameter.name == 'state_timeout_s':
                self.settings.state_timeout_s = float(parameter.value)
            if parameter.name in RUNTIME_PARAMETERS:
                self.get_logger().info(f'{parameter.name} set to {parameter.value}')
        return SetParametersResult(successful=True)

    def on_start(self, request: Trigger.Request, response: Trigger.Response
                 ) -> Trigger.Response:
        """Start the task (``planner/start``); refused while it runs or after it ended."""
        matched = self._matched()
        if self.planner is None:
            response.success, response.message = False, arm_source.WAITING
        elif self.state == MOVING or self.start_requested:
            response.success, response.message = False, 'the task is already running'
        elif self.state == DONE:
            response.success, response.message = False, 'the task is done; restart the node'
        elif self.state != IDLE:
            response.success = False
            response.message = (f'a goal is {self.state}: {topics.START_SERVICE} starts the '
                                "scenario's task only as the first task")
        elif matched < self.settings.wait_for_subscribers:
            response.success = False
            response.message = (f'waiting for {self.settings.wait_for_subscribers} '
                                f'subscribers of {self.commands.label()} ({matched} matched)')
        else:
            self.start_requested = True
            response.success = True
            response.message = (f'starting {self.task_name}' if self.q is not None else
                                f'{self.task_name} starts at the first joint state')
            self.get_logger().info(response.message)
        return response

    def _matched(self) -> int:
        """Return the commands' matched subscriptions (:meth:`PlannerOutputs.matched`)."""
        return self.outputs.matched(every_report=self.settings.wait_for_recorder)

    def on_state(self, msg: JointState) -> None:
        """Keep the latest measured configuration (none before the arm is known)."""
        if self.planner is None:
            return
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
        """
        Age of the latest joint state, s.

        From its stamp, or from its receive time where the stamp is unset or implausible
        (zero, in the future, or older than the stale timeout).
        """
        stamped_ns = self.q_stamp.sec * 10**9 + self.q_stamp.nanosec
        age_s = (now.nanoseconds - stamped_ns) * 1e-9
        if stamped_ns == 0 or not 0.0 <= age_s <= self.settings.state_timeout_s:
            age_s = (now.nanoseconds - self.q_received_ns) * 1e-9
        return age_s

    def on_locked(self, msg: JointState) -> None:
        """Switch to the reduced Jacobian of the reported locked set from the next tick."""
        if self.planner is None:
            self.pending_locked = msg
            return
        unknown = [n for n in msg.name if n not in self.joint_names]
        if unknown or len(set(msg.name)) != len(msg.name):
            self.rejected['locked_joints'] += 1
            self.get_logger().error(f'locked set {list(msg.name)} ignored: unknown or '
                                    'duplicate joints', throttle_duration_sec=1.0)
            return
        current = self.sequencer.planner
        at_rest = current is None or current.at_rest or self.sequencer.state != MOVING
        if self.sequencer.set_locked(tuple(self.joint_names.index(n) for n in msg.name),
                                     self.q):
            if at_rest:
                self.get_logger().warning(f'locked joints {list(msg.name)} while the arm is '
                                          f'at rest ({self.state}): no switch')
            else:
                self.get_logger().warning(f'locked joints {list(msg.name)}: reduced '
                                          f'Jacobian from tick {self.tick}')
            self.publish_status()

    def on_tick(self) -> None:
        """Compute and publish one command (nothing until the first joint state)."""
        if self.planner is None or self.q is None:
            return
        now = self.get_clock().now()
        age_s = (now.nanoseconds - self.q_received_ns) * 1e-9
        sequencer = self.sequencer
        if sequencer.state == IDLE:
            wanted = self.settings.wait_for_subscribers
            if not (self.start_requested and self._matched() >= wanted):
                return
            sequencer.start(self.planner, self.task_name)
            self._sync_state()
        if age_s > self.settings.state_timeout_s:
            # Stale: hold still, task time pauses; it resumes with the next valid state.
            command = sequencer.hold(self.q, f'no valid joint state for {age_s:.2f} s '
                                     f'(timeout {self.settings.state_timeout_s} s)')
            if self.state == MOVING:
                self.get_logger().warning(command.reason, throttle_duration_sec=1.0)
        else:
            command = sequencer.step(self.q, measurement_age_s=self._measurement_age_s(now))
        self.tick = sequencer.tick
        self._sync_state()
        if command is None:
            return
        if command.mode != self.last_mode:
            detail = f': {command.reason}' if command.reason else ''
            self.get_logger().info(f'mode {command.mode}{detail}')
            self.last_mode = command.mode
        self.outputs.publish_tick(command, now.to_msg(), self.q_stamp, self.joint_names,
                                  self.command_order)
        if command.jump is not None:
            self.last_jump = command
            self.get_logger().warning(
                f'switch at t = {command.time:.3f} s: jump {np.linalg.norm(command.jump):.4e}'
                ' rad/s')
            self.on_diagnostics()
        self.last = command

    def _status_values(self) -> dict:
        task = self.sequencer.task_name if self.sequencer is not None else ''
        values = {'state': self.state, 'task': task or self.task_name,
                  'reason': self.state_reason}
        values.update(goal_values(self.sequencer, self.goal_settings, self.goal_rejection))
        if self.planner is None:
            values.update({'arm_source': self.arm_choice.label(), 'arm': arm_source.WAITING})
            return values
        values.update(self.arm_values)
        values.update({'c_source': self.c_source,
                       'compensation': self.compensation_warning or 'on',
                       'command_topics': self.commands.label()})
        if self.last is not None:
            values.update({'mode': self.last.mode, 'task_time_s': self.last.time,
                           'c': self.last.c,
                           'locked_joints': [self.joint_names[k] for k in self.last.locked]})
        return values

    def publish_status(self) -> None:
        """Publish the task's state on ``planner/status`` (latched)."""
        self.outputs.status_pub.publish(status(
            NODE_NAME, self.task_name, status_level(self.state, self.compensation_warning),
            f'{self.state}: {self.state_reason}', self._status_values()))

    def on_diagnostics(self) -> None:
        """Report state, mode, c in use and the jump seen at the last switch."""
        values = self._status_values()
        level, message, extra = diagnostic_summary(self.state, self.state_reason, self.last,
                                                   self.rejected, self.compensation_warning)
        values.update(extra)
        if self.last_jump is not None:
            values['jump_time_s'] = self.last_jump.time
            values['jump_norm_rad_s'] = float(np.linalg.norm(self.last_jump.jump))
            values['jump_rad_s'] = self.last_jump.jump
        self.outputs.diag_pub.publish(diagnostics(self.get_clock().now().to_msg(), NODE_NAME,
                                                  NODE_NAME, level, message, values))


def main(args: list[str] | None = None) -> int:
    """Run the planner."""
    return run_node(PlannerNode, NODE_NAME, args)


if __name__ == '__main__':
    raise SystemExit(main())
