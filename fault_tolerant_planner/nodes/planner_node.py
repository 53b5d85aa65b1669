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

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from fault_tolerant_planner import topics
from fault_tolerant_planner.core import rate_kernel
from fault_tolerant_planner.core.coefficient_file import load_coefficient_file
from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.core.kinematics import forward_kinematics
from fault_tolerant_planner.core.online_planner import DEFAULT_GAIN, Mode, OnlinePlanner
from fault_tolerant_planner.core.scenario import load_scenario, Scenario
from fault_tolerant_planner.core.task_sequence import TaskSequencer, TaskState
from fault_tolerant_planner.nodes import arm_source
from fault_tolerant_planner.nodes.command_interface import (
    declare_command_parameters, forward_message)
from fault_tolerant_planner.nodes.conversions import (
    diagnostics, joint_positions, joint_state, MessageError, point_stamped, status, task_time)
from fault_tolerant_planner.nodes.goal_input import (
    declare_goal_parameters, goal_of_path, goal_of_point, goal_planner, goal_values, GoalError)
from fault_tolerant_planner.nodes.node_support import PackageNode, run_node
from fault_tolerant_planner.nodes.qos import PROFILES
from fault_tolerant_planner.paths import config_file
from geometry_msgs.msg import PointStamped
from nav_msgs.msg import Path
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from sensor_msgs.msg import JointState, TimeReference
from std_msgs.msg import Float64, Float64MultiArray, String
from std_srvs.srv import Trigger

NODE_NAME = 'planner'
LEVELS = {Mode.INFEASIBLE: DiagnosticStatus.ERROR, Mode.STALE: DiagnosticStatus.ERROR,
          Mode.DAMPED: DiagnosticStatus.WARN}
"""Diagnostic level of a mode (others are OK)."""

IDLE, MOVING, DONE = TaskState.IDLE, TaskState.MOVING, TaskState.DONE
"""States of the task on ``planner/status`` (all of them: :class:`TaskState`)."""

WARM_UP_STEP = np.array([0.05, 0.0, 0.0])
"""The goal planned (and dropped) at start, from the scenario's start tip position, m."""

RUNTIME_PARAMETERS = ('feedback_gain', 'state_timeout_s')
"""Parameters that ``ros2 param set`` may change while the node runs (validated)."""


class PlannerNode(PackageNode):
    """Thin ROS shell over :class:`~fault_tolerant_planner.core.online_planner.OnlinePlanner`."""

    def __init__(self, **node_options) -> None:
        """
        Declare parameters, load scenario and c_k(t), connect topics; wait for the arm.

        :param node_options: passed to :class:`rclpy.node.Node` (context, overrides, ...).
        """
        super().__init__(NODE_NAME, **node_options)
        declare = self.declare_checked
        scenario_file = declare('scenario', 'scenario_4_3.yaml',
                                'Scenario YAML (name in config/ or path): arm, start, path')
        ck_file = declare('coefficient_file', '',
                          'c_k(t) file from `ftplanner precompute`; empty: constant c')
        c_constant = declare('c_constant', 0.0,
                             'Constant c used without a c_k(t) file, rad^2/(m^3 s)',
                             floating_range=(-1.0, 1.0))
        self.rate_hz = declare('rate_hz', 20.0, 'Command rate, Hz',
                               floating_range=(1.0, 1000.0))
        self.frame_id = declare('frame_id', 'base', 'Frame of the end-effector points')
        feedback_gain = declare(
            'feedback_gain', DEFAULT_GAIN,
            'K of the task-space feedback xd_d + K (x_d - x), 1/s; 0: open loop as the paper',
            floating_range=(0.0, 20.0), read_only=False)
        self.state_timeout_s = declare(
            'state_timeout_s', 0.5,
            'Hold zero velocity if no valid joint state arrived for this long, s',
            floating_range=(0.01, 10.0), read_only=False)
        self.autostart = declare('autostart', False,
                                 'Start the task at the first joint state, without '
                                 f'{topics.START_SERVICE}')
        self.wait_for_subscribers = declare(
            'wait_for_subscribers', 0,
            'Start the task only once this many subscriptions of the command topics (summed)'
            ' have matched', integer_range=(0, 100))
        self.wait_for_recorder = declare(
            'wait_for_recorder', False,
            'Start the task only once every topic published each tick (task time, desired '
            'and actual position, c) has a matched subscription: a recorder records all of '
            'the task')
        self.arm_choice = arm_source.declare_arm_parameters(self, "the scenario's arm file")
        self.commands = declare_command_parameters(self)
        self.ck_file, self.c_constant, self.feedback_gain = ck_file, c_constant, feedback_gain
        if not scenario_file:
            raise ConfigError('parameter scenario', 'must name a scenario file')
        self.scenario_path = config_file(scenario_file)
        scenario = load_scenario(self.scenario_path,
                                 check_task=self.arm_choice.source == arm_source.FILE)
        self.file_arm = scenario.arm
        self.task_name = scenario.name
        self.goal_settings = declare_goal_parameters(self, scenario.lock_joint)
        self.threshold = scenario.position_threshold
        self.sequencer: TaskSequencer | None = None
        self.goal_rejection = ''
        if abs(self.rate_hz * scenario.control_interval - 1.0) > 1e-9:
            self.get_logger().warning(
                f"rate_hz {self.rate_hz} differs from the scenario's control interval "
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
        self.start_requested = self.autostart
        self.tick = 0
        self.last = None
        self.last_mode = None
        self.last_jump = None
        publisher = self.counting_publisher
        self.command_pub = (publisher(JointState, topics.JOINT_COMMANDS.name,
                                      PROFILES[topics.JOINT_COMMANDS])
                            if self.commands.joint_state else None)
        self.forward_pub = (publisher(Float64MultiArray, self.commands.topic,
                                      PROFILES[topics.FORWARD_COMMANDS])
                            if self.commands.forward else None)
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
        if rate_kernel.HAVE_NUMBA:
            self.get_logger().debug(f'kernels ready in {rate_kernel.warm_up():.3f} s')
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.create_timer(1.0 / self.rate_hz, self.on_tick)
        self.create_timer(1.0, self.on_diagnostics)
        self.publish_status()
        if self.planner is None:
            self.get_logger().info(f'planning {scenario.name} at {self.rate_hz} Hz: '
                                   f'{arm_source.WAITING}')
        else:
            self._log_plan()

    def _log_plan(self) -> None:
        self.get_logger().info(
            f'planning {self.task_name} at {self.rate_hz} Hz with {self.c_source} for '
            f'{self.arm_choice.label()} arm {self.arm_values["arm"]} '
            f'({len(self.joint_names)} joints, tip {self.arm_values["tip_link"]}), commands on '
            f'{self.commands.label()}; '
            + ('starts at the first joint state' if self.autostart else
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
        if self.ck_file:
            ck = load_coefficient_file(config_file(self.ck_file), scenario=scenario)
            coefficient, c_source = ck.function, f'c_k(t) from {self.ck_file}'
            warning = (f'{self.ck_file} is marked no gain: its c(t) does not beat c = 0 '
                       '(written with --allow-no-gain, for study)' if ck.no_gain else '')
        else:
            c_constant = self.c_constant
            coefficient = (lambda t: c_constant)
            c_source = f'constant c = {c_constant}'
            warning = ('no c_k(t) file (parameter coefficient_file): compensation is off'
                       if c_constant == 0.0 else
                       f'no c_k(t) file (parameter coefficient_file): constant c = {c_constant}')
        order = self.commands.order(scenario.arm.joint_names)
        plan = goal_planner(scenario.arm, self.goal_settings, dt=1.0 / self.rate_hz,
                            threshold=self.threshold)
        try:
            planner = OnlinePlanner(scenario.arm, scenario.path(), coefficient,
                                    period_s=1.0 / self.rate_hz,
                                    feedback_gain=self.feedback_gain)
        except ValueError as exc:
            raise ConfigError('parameter feedback_gain', str(exc)) from None
        self.planner, self.command_order = planner, order
        if self.sequencer is not None:
            self.sequencer.close()
        self.sequencer = TaskSequencer(scenario.arm, period_s=1.0 / self.rate_hz, plan=plan,
                                       make_planner=self._task_planner)
        start = scenario.start_configuration
        self.sequencer.warm_up(start, forward_kinematics(scenario.arm, start) + WARM_UP_STEP)
        self.c_source, self.compensation_warning = c_source, warning
        self.joint_names = scenario.arm.joint_names
        self.arm_values = arm_source.arm_values(scenario.arm, self.arm_choice.label())
        self.q = None

    def _task_planner(self, path, c_of_t) -> OnlinePlanner:
        """Return the tick planner of a goal's plan (the full arm; locked set set later)."""
        return OnlinePlanner(self.sequencer.model, path, c_of_t, period_s=1.0 / self.rate_hz,
                             feedback_gain=self.feedback_gain)

    def on_goal(self, msg: PointStamped) -> None:
        """Take a goal from ``planner/goal``."""
        self._take_goal(lambda: goal_of_point(msg, self.frame_id))

    def on_path(self, msg: Path) -> None:
        """Take waypoints from ``planner/path`` (the orientations are ignored)."""
        self._take_goal(lambda: goal_of_path(msg, self.frame_id))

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
        for parameter in parameters:
            if parameter.name == 'feedback_gain':
                limit = 2.0 * self.rate_hz
                if not 0.0 <= parameter.value < limit:
                    return SetParametersResult(successful=False, reason=(
                        f'feedback_gain must be in [0, {limit}) 1/s (stability at '
                        f'{self.rate_hz} Hz)'))
        for parameter in parameters:
            if parameter.name == 'feedback_gain':
                self.feedback_gain = float(parameter.value)
                if self.planner is not None:
                    self.planner.feedback_gain = self.feedback_gain
                if self.sequencer is not None and self.sequencer.planner is not None:
                    self.sequencer.planner.feedback_gain = self.feedback_gain
            elif parameter.name == 'state_timeout_s':
                self.state_timeout_s = float(parameter.value)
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
        elif matched < self.wait_for_subscribers:
            response.success = False
            response.message = (f'waiting for {self.wait_for_subscribers} subscribers of '
                                f'{self.commands.label()} ({matched} matched)')
        else:
            self.start_requested = True
            response.success = True
            response.message = (f'starting {self.task_name}' if self.q is not None else
                                f'{self.task_name} starts at the first joint state')
            self.get_logger().info(response.message)
        return response

    def _matched(self) -> int:
        """
        Return the subscriptions matched by the command publishers, summed.

        With ``wait_for_recorder``, 0 while a topic published each tick has none: each
        publisher matches a subscriber on its own, a little apart in time.
        """
        reports = (self.time_pub, self.desired_pub, self.actual_pub, self.c_pub)
        if self.wait_for_recorder and any(p.get_subscription_count() == 0 for p in reports):
            return 0
        return sum(pub.get_subscription_count() for pub in (self.command_pub, self.forward_pub)
                   if pub is not None)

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
        if stamped_ns == 0 or not 0.0 <= age_s <= self.state_timeout_s:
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
            if not (self.start_requested and self._matched() >= self.wait_for_subscribers):
                return
            sequencer.start(self.planner, self.task_name)
            self._sync_state()
        if age_s > self.state_timeout_s:
            # Stale: hold still, task time pauses; it resumes with the next valid state.
            command = sequencer.hold(self.q, f'no valid joint state for {age_s:.2f} s '
                                     f'(timeout {self.state_timeout_s} s)')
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
        self._publish(command, now.to_msg())

    def _publish(self, command, stamp) -> None:
        if self.command_pub is not None:
            self.command_pub.publish(joint_state(self.joint_names, command.position,
                                                 command.velocity, stamp))
        if self.forward_pub is not None:
            self.forward_pub.publish(forward_message(command.velocity, self.command_order))
        self.time_pub.publish(task_time(stamp, command.time, command.mode))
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
        level = DiagnosticStatus.WARN if self.compensation_warning else DiagnosticStatus.OK
        if self.state in (TaskState.REJECTED, TaskState.STOPPED):
            level = DiagnosticStatus.WARN
        self.status_pub.publish(status(NODE_NAME, self.task_name, level,
                                       f'{self.state}: {self.state_reason}',
                                       self._status_values()))

    def on_diagnostics(self) -> None:
        """Report state, mode, c in use and the jump seen at the last switch."""
        values = self._status_values()
        level, message = DiagnosticStatus.OK, f'{self.state}: {self.state_reason}'
        if self.last is not None:
            values.update({'limit_scale': self.last.scale,
                           'sigma_min_m_per_rad': self.last.sigma_min,
                           'mode_reason': self.last.reason})
            level = LEVELS.get(self.last.mode, DiagnosticStatus.OK)
            message = self.last.mode + (f': {self.last.reason}' if self.last.reason else '')
            if self.last.scale < 1.0:
                level = max(level, DiagnosticStatus.WARN)
        if self.state in (TaskState.REJECTED, TaskState.STOPPED):
            level = max(level, DiagnosticStatus.WARN)
            message = f'{self.state}: {self.state_reason}'
        values.update({'rejected_goals': self.rejected['goals'],
                       'rejected_joint_states': self.rejected['joint_states'],
                       'rejected_locked_sets': self.rejected['locked_joints'],
                       'rejected_robot_descriptions': self.rejected['robot_descriptions']})
        if any(self.rejected.values()) or self.compensation_warning:
            level = max(level, DiagnosticStatus.WARN)
        if self.compensation_warning:
            message += f'; {self.compensation_warning}'
        if self.last_jump is not None:
            values['jump_time_s'] = self.last_jump.time
            values['jump_norm_rad_s'] = float(np.linalg.norm(self.last_jump.jump))
            values['jump_rad_s'] = self.last_jump.jump
        self.diag_pub.publish(diagnostics(self.get_clock().now().to_msg(), NODE_NAME,
                                          NODE_NAME, level, message, values))


def main(args: list[str] | None = None) -> int:
    """Run the planner."""
    return run_node(PlannerNode, NODE_NAME, args)


if __name__ == '__main__':
    raise SystemExit(main())
