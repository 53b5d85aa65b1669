"""
The two velocity commands of the graph: ``joint_commands`` and a ros2_control controller's.

Parameters (:func:`declare_command_parameters`, the same in the planner, sim_arm and the fault
monitor, so that all three follow one choice):

* ``command_interface``: ``joint_state`` (default: ``joint_commands``, ``sensor_msgs/JointState``
  by joint name), ``forward_velocity`` (``std_msgs/Float64MultiArray`` as
  ``forward_command_controller`` / ``velocity_controllers/JointGroupVelocityController`` take
  it) or ``both``. The planner publishes the chosen ones; sim_arm and the monitor read
  ``joint_commands`` unless the choice is ``forward_velocity``.
* ``command_topic``: the Float64MultiArray topic (default
  ``forward_velocity_controller/commands``).
* ``command_joints``: the joint order of its ``data`` (the controller's ``joints``); unset or
  empty: the arm's order. It must be a permutation of the arm's joints.
"""

from dataclasses import dataclass

from fault_tolerant_planner import topics
from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.nodes.conversions import MessageError
from fault_tolerant_planner.nodes.qos import PROFILES
import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

JOINT_STATE, FORWARD_VELOCITY, BOTH = 'joint_state', 'forward_velocity', 'both'
INTERFACES = (JOINT_STATE, FORWARD_VELOCITY, BOTH)
"""Values of ``command_interface``."""


@dataclass(frozen=True)
class CommandChoice:
    """
    Which velocity commands a node publishes or reads.

    :ivar interface: one of :data:`INTERFACES`.
    :ivar topic: the Float64MultiArray topic.
    :ivar joints: ``command_joints`` as given (empty: the arm's order).
    """

    interface: str
    topic: str
    joints: tuple[str, ...]

    @property
    def joint_state(self) -> bool:
        """Tell whether ``joint_commands`` is part of the choice."""
        return self.interface in (JOINT_STATE, BOTH)

    @property
    def forward(self) -> bool:
        """Tell whether the Float64MultiArray command is part of the choice."""
        return self.interface in (FORWARD_VELOCITY, BOTH)

    def order(self, joint_names: tuple[str, ...]) -> np.ndarray:
        """
        Return, for each entry of a Float64MultiArray, the index of its arm joint.

        :param joint_names: the arm's joints, in kinematic order.
        :return: shape (n,) ints: ``data[i]`` is the velocity of ``joint_names[order[i]]``.
        :raises ConfigError: ``command_joints`` is not a permutation of ``joint_names``.
        """
        joints = self.joints or tuple(joint_names)
        if sorted(joints) != sorted(joint_names):
            raise ConfigError('parameter command_joints', f'{list(joints)} is not a '
                              f"permutation of the arm's joints {list(joint_names)}")
        return np.array([joint_names.index(name) for name in joints], dtype=int)

    def label(self) -> str:
        """Return the topics of the choice, for logs and diagnostics."""
        names = ([topics.JOINT_COMMANDS.name] if self.joint_state else []) + (
            [self.topic] if self.forward else [])
        return ' and '.join(names)


def declare_command_parameters(node) -> CommandChoice:
    """
    Declare ``command_interface``, ``command_topic`` and ``command_joints``.

    :param node: a :class:`~fault_tolerant_planner.nodes.node_support.PackageNode`.
    :raises ConfigError: an unknown interface, an empty topic, repeated joints.
    """
    interface = node.declare_checked(
        'command_interface', JOINT_STATE,
        f'Velocity commands: {JOINT_STATE} ({topics.JOINT_COMMANDS.name}), {FORWARD_VELOCITY} '
        f'(Float64MultiArray on command_topic) or {BOTH}')
    topic = node.declare_checked('command_topic', topics.FORWARD_COMMANDS.name,
                                 'Float64MultiArray velocity command topic (ros2_control)')
    descriptor = ParameterDescriptor(
        description='Joint order of the Float64MultiArray command (empty: the arm order)',
        read_only=True)
    try:
        joints = node.declare_parameter('command_joints', Parameter.Type.STRING_ARRAY,
                                        descriptor).value
    except Exception as exc:  # noqa: B902 - rclpy raises several kinds for a bad override
        raise ConfigError('parameter command_joints', 'must be a list of joint names: '
                          + (str(exc).strip().splitlines() or [type(exc).__name__])[0]
                          ) from None
    joints = tuple(name for name in (joints or ()) if name)
    if interface not in INTERFACES:
        raise ConfigError('parameter command_interface', f'must be one of {list(INTERFACES)}, '
                          f'got {interface!r}')
    if not topic:
        raise ConfigError('parameter command_topic', 'must name a topic')
    if len(set(joints)) != len(joints):
        raise ConfigError('parameter command_joints', f'repeats a joint: {list(joints)}')
    return CommandChoice(interface, topic, joints)


def subscribe_commands(node, choice: CommandChoice, on_joint_state, on_forward) -> None:
    """
    Subscribe ``node`` to the commands its ``command_interface`` names.

    ``joint_commands`` (JointState, to ``on_joint_state``) unless the choice is forward
    velocity only, then the Float64MultiArray ``command_topic`` (to ``on_forward``).
    """
    if choice.joint_state:
        node.create_subscription(JointState, topics.JOINT_COMMANDS.name, on_joint_state,
                                 PROFILES[topics.JOINT_COMMANDS])
    else:
        node.create_subscription(Float64MultiArray, choice.topic, on_forward,
                                 PROFILES[topics.FORWARD_COMMANDS])


def forward_message(velocity: np.ndarray, order: np.ndarray) -> Float64MultiArray:
    """Return the Float64MultiArray of joint velocities (rad/s, arm order) in ``order``."""
    return Float64MultiArray(data=[float(velocity[k]) for k in order])


def forward_velocity(msg: Float64MultiArray, order: np.ndarray) -> np.ndarray:
    """
    Return the velocities (rad/s, shape (n,), arm order) of a Float64MultiArray command.

    :raises MessageError: a length other than n, or non-finite values.
    """
    data = np.asarray(msg.data, dtype=float)
    if data.shape != order.shape:
        raise MessageError(f'{len(data)} values for {len(order)} joints')
    if not np.all(np.isfinite(data)):
        raise MessageError('non-finite velocity')
    velocity = np.empty(len(order))
    velocity[order] = data
    return velocity
