"""
Names and message types of the graph's topics and services: their one home.

Every name is relative, so a namespace (``-r __ns:=/arm1``) or a remap moves it. The message
type is the ROS interface name (``package/msg/Name``) so that this module imports no rclpy or
message package: nodes, the recorder, the demo and the log review all read it.
See the README, "The ROS graph", for who publishes and who subscribes.
"""

from dataclasses import dataclass


@dataclass(frozen=True)
class Topic:
    """A topic of the graph: relative name and ROS interface type name."""

    name: str
    type: str  # noqa: A003 - the ROS word for it


JOINT_COMMANDS = Topic('joint_commands', 'sensor_msgs/msg/JointState')
"""Planner -> arm: position = q + qd dt (rad), velocity = qd (rad/s), by joint name."""

JOINT_STATES = Topic('joint_states', 'sensor_msgs/msg/JointState')
"""Arm -> planner, monitor: measured position (rad) and velocity (rad/s)."""

JOINT_LOCK = Topic('fault/joint_lock', 'std_msgs/msg/String')
"""Anyone -> arm, monitor: ``data`` = the name of the joint that locked."""

LOCKED_JOINTS = Topic('planner/locked_joints', 'sensor_msgs/msg/JointState')
"""Monitor -> planner (latched): name = locked joints, position = lock angles (rad)."""

DESIRED_POSITION = Topic('planner/desired_position', 'geometry_msgs/msg/PointStamped')
"""Planner: x_d at the tick's time (m)."""

ACTUAL_POSITION = Topic('planner/actual_position', 'geometry_msgs/msg/PointStamped')
"""Planner: FK of the measured q, stamped with the measurement's time (m)."""

COEFFICIENT = Topic('planner/coefficient', 'std_msgs/msg/Float64')
"""Planner: c in use at the tick, rad^2/(m^3 s)."""

VELOCITY_JUMP = Topic('planner/velocity_jump', 'sensor_msgs/msg/JointState')
"""Planner (latched): velocity = the command step at a switch, rad/s."""

TASK_TIME = Topic('planner/task_time', 'sensor_msgs/msg/TimeReference')
"""Planner, every tick: header.stamp = the stamp of that tick's command, time_ref = its task
time t_k = k dt (from zero), source = the planner's mode. Review numbers ticks from it."""

STATUS = Topic('planner/status', 'diagnostic_msgs/msg/DiagnosticStatus')
"""Planner (latched): the task's state (idle, moving, done, ...) with its reason."""

DIAGNOSTICS = Topic('diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')
"""All nodes: mode, c, locked set, jump, rejected input."""

ROBOT_DESCRIPTION = Topic('robot_description', 'std_msgs/msg/String')
"""robot_state_publisher or sim_arm (latched) -> nodes with ``arm_source: topic``: URDF text."""

FORWARD_COMMANDS = Topic('forward_velocity_controller/commands', 'std_msgs/msg/Float64MultiArray')
"""Planner -> a ros2_control ``JointGroupVelocityController`` (and sim_arm, monitor, with
``command_interface: forward_velocity``): qd (rad/s) in the order of ``command_joints``. The
default name; parameter ``command_topic`` moves it."""

GOAL = Topic('planner/goal', 'geometry_msgs/msg/PointStamped')
"""Anyone (RViz "Publish Point", Foxglove, a script) -> planner: a target tip position in the
planner's ``frame_id`` (the arm's base frame), m."""

GOAL_PATH = Topic('planner/path', 'nav_msgs/msg/Path')
"""Anyone -> planner: waypoints visited in order along straight segments, in ``frame_id``, m;
the orientations are ignored."""

START_SERVICE = 'planner/start'
"""``std_srvs/srv/Trigger``: start the task (with ``autostart`` false)."""

PLANNER_TOPICS = (JOINT_COMMANDS, DESIRED_POSITION, ACTUAL_POSITION, COEFFICIENT,
                  VELOCITY_JUMP, TASK_TIME, STATUS)
"""What the planner publishes."""

PACKAGE_TOPICS = (JOINT_COMMANDS, JOINT_STATES, JOINT_LOCK, LOCKED_JOINTS, DESIRED_POSITION,
                  ACTUAL_POSITION, COEFFICIENT, VELOCITY_JUMP, TASK_TIME, STATUS, DIAGNOSTICS,
                  GOAL, GOAL_PATH)
"""Every topic of the package: the recorder subscribes to these from its start."""
