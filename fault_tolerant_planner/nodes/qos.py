"""QoS profiles of the graph's topics (see README, "The graph")."""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# joint_commands and joint_states: reliable, volatile, depth 10.
STREAM = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
# fault/joint_lock: reliable and volatile, so a plain `ros2 topic pub` matches.
EVENT = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                   reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE)
# planner/locked_joints: the latest locked set, kept for late joiners.
LATCHED = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)

TOPIC_COMMANDS = 'joint_commands'
TOPIC_STATES = 'joint_states'
TOPIC_LOCK = 'fault/joint_lock'
TOPIC_LOCKED = 'planner/locked_joints'
TOPIC_DIAGNOSTICS = 'diagnostics'
TOPIC_DESIRED = 'planner/desired_position'
TOPIC_ACTUAL = 'planner/actual_position'
TOPIC_COEFFICIENT = 'planner/coefficient'
TOPIC_JUMP = 'planner/velocity_jump'
