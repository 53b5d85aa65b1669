"""QoS profiles of the graph's topics (names and types: :mod:`fault_tolerant_planner.topics`)."""

from fault_tolerant_planner import topics
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

STREAM = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
"""joint_commands, joint_states, forward_velocity_controller/commands: reliable, volatile,
depth 10 (what a ros2_control controller subscribes with, the system default)."""

EVENT = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                   reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE)
"""fault/joint_lock, planner/goal, planner/path: reliable and volatile, as ``ros2 topic pub``
offers by default (and RViz's "Publish Point")."""

LATCHED = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""planner/locked_joints, planner/velocity_jump, robot_description: the latest, for late
joiners (robot_state_publisher offers robot_description so)."""

HISTORY = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""planner/status: its last ten changes, for late joiners (a recorder that matched late)."""

REPORT = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
"""The planner's per-tick reports and diagnostics (rclpy's default profile, depth 10)."""

PROFILES = {
    topics.JOINT_COMMANDS: STREAM, topics.JOINT_STATES: STREAM, topics.JOINT_LOCK: EVENT,
    topics.LOCKED_JOINTS: LATCHED, topics.VELOCITY_JUMP: LATCHED, topics.STATUS: HISTORY,
    topics.DESIRED_POSITION: REPORT, topics.ACTUAL_POSITION: REPORT,
    topics.COEFFICIENT: REPORT, topics.TASK_TIME: REPORT, topics.DIAGNOSTICS: REPORT,
    topics.ROBOT_DESCRIPTION: LATCHED, topics.FORWARD_COMMANDS: STREAM,
    topics.GOAL: EVENT, topics.GOAL_PATH: EVENT,
}
"""The profile each package topic is published with (the recorder subscribes with it)."""
