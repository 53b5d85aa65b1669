"""
Where a node takes its arm from: its file, a ``robot_description`` parameter or topic.

Parameters (:func:`declare_arm_parameters`):

* ``arm_source``: ``file`` (default: the scenario's arm, or the fault monitor's ``arm``),
  ``parameter`` (URDF text in the ``robot_description`` parameter) or ``topic`` (the
  ``robot_description`` topic, ``std_msgs/String``, transient_local and reliable, as
  ``robot_state_publisher`` publishes it).
* ``robot_description``: the URDF text for ``arm_source: parameter``.
* ``base_link``, ``tip_link``: the chain's ends in the description; empty: those of the file's
  arm when it is a URDF arm and the description has those links, else the URDF's root and its
  only leaf (:func:`~fault_tolerant_planner.core.urdf_chain.arm_from_urdf_robot`).

A description gives the kinematics and the URDF's ``<limit>`` tags. For each joint the file's
arm also names, the tighter speed and position limits of the two and the file's acceleration
limit (URDF has no field for it) are used: the file may override what the URDF says. A
description of the file's own arm (same joints, same tip position and position Jacobian to
1e-9 at seeded configurations, such as the URDF export of a DH arm that sim_arm publishes) is
that arm: the file's model is kept, so a c_k(t) file made for it still applies.
"""

from dataclasses import dataclass
from pathlib import Path

from fault_tolerant_planner import topics
from fault_tolerant_planner.core.arm_model import ArmModel, URDF, URDF_SUFFIXES
from fault_tolerant_planner.core.config_fields import load_yaml_mapping
from fault_tolerant_planner.core.errors import ConfigError
import numpy as np

FILE, PARAMETER, TOPIC = 'file', 'parameter', 'topic'
SOURCES = (FILE, PARAMETER, TOPIC)
"""Values of ``arm_source``."""

WAITING = f'waiting for {topics.ROBOT_DESCRIPTION.name}'
"""Status text of a node whose arm comes from the topic before one has arrived."""


@dataclass(frozen=True)
class ArmChoice:
    """
    The arm parameters of a node.

    :ivar source: one of :data:`SOURCES`.
    :ivar description: URDF text of the ``robot_description`` parameter ('' if unset).
    :ivar base_link: chain base link ('' = default).
    :ivar tip_link: chain tip link ('' = default).
    """

    source: str
    description: str
    base_link: str
    tip_link: str

    def label(self) -> str:
        """Return how diagnostics name the source (``file``, ``robot_description topic``)."""
        return self.source if self.source == FILE else (
            f'{topics.ROBOT_DESCRIPTION.name} {self.source}')


def declare_arm_parameters(node, file_hint: str) -> ArmChoice:
    """
    Declare ``arm_source``, ``robot_description``, ``base_link``, ``tip_link``.

    :param node: a :class:`~fault_tolerant_planner.nodes.node_support.PackageNode`.
    :param file_hint: what ``arm_source: file`` means for this node (for the descriptions).
    :return: the values given.
    :raises ConfigError: an unknown source, or ``parameter`` with an empty description.
    """
    declare = node.declare_checked
    source = declare('arm_source', FILE,
                     f'Where the arm comes from: {FILE} ({file_hint}), {PARAMETER} (URDF text '
                     f'in robot_description) or {TOPIC} (the {topics.ROBOT_DESCRIPTION.name} '
                     'topic, transient_local)')
    description = declare('robot_description', '', 'URDF text (arm_source parameter)')
    base_link = declare('base_link', '', 'URDF base link of the chain (empty: default)')
    tip_link = declare('tip_link', '', 'URDF tip link of the chain (empty: default)')
    if source not in SOURCES:
        raise ConfigError('parameter arm_source', f'must be one of {list(SOURCES)}, got '
                          f'{source!r}')
    if source == PARAMETER and not description.strip():
        raise ConfigError('parameter robot_description',
                          'is empty; arm_source parameter needs the URDF text')
    return ArmChoice(source, description, base_link, tip_link)


def description_arm(text: str, choice: ArmChoice, file_arm: ArmModel | None, *,
                    source: str) -> ArmModel:
    """
    Build the arm of a URDF description with the file arm's limit overrides.

    :param text: URDF XML (expanded xacro).
    :param choice: the node's base and tip link parameters.
    :param file_arm: the node's file arm (for default links and limits), or None.
    :param source: where the text came from, for the error line.
    :raises ConfigError: a URDF that does not parse, a missing or ambiguous tip, an unsupported
        joint, fewer than 4 joints, missing limits, or limits that contradict the file's.
    """
    from fault_tolerant_planner.core.urdf_chain import arm_from_urdf_robot, parse_urdf
    if not text.strip():
        raise ConfigError('urdf', 'is empty', source=source)
    robot = parse_urdf(text, source=source)
    base, tip = choice.base_link or None, choice.tip_link or None
    if file_arm is not None and file_arm.convention == URDF:
        if base is None and file_arm.base_link in robot.link_map:
            base = file_arm.base_link
        if tip is None and file_arm.tip_link in robot.link_map:
            tip = file_arm.tip_link
    arm = arm_from_urdf_robot(robot, base_link=base, tip_link=tip, source=source)
    if file_arm is None:
        return arm
    arm = with_file_limits(arm, file_arm, source=source)
    if same_kinematics(arm, file_arm):
        return file_arm.with_limits(velocity=arm.velocity_limit,
                                    acceleration=arm.acceleration_limit,
                                    lower=arm.position_lower, upper=arm.position_upper)
    return arm


def same_kinematics(arm: ArmModel, other: ArmModel, *, samples: int = 20,
                    tolerance: float = 1e-9) -> bool:
    """
    Tell whether two models are one arm: same joints, tip and Jacobian at seeded q.

    :param samples: configurations drawn uniformly within the limits (+-pi where none).
    :param tolerance: largest difference of tip position (m) and Jacobian entry (m/rad).
    """
    from fault_tolerant_planner.core.kinematics import forward_kinematics, position_jacobian
    if arm.joint_names != other.joint_names:
        return False
    lower = np.where(np.isfinite(arm.position_lower), arm.position_lower, -np.pi)
    upper = np.where(np.isfinite(arm.position_upper), arm.position_upper, np.pi)
    for q in np.random.default_rng(0).uniform(lower, upper, (samples, arm.n_joints)):
        if (np.abs(forward_kinematics(arm, q) - forward_kinematics(other, q)).max() > tolerance
                or np.abs(position_jacobian(arm, q)
                          - position_jacobian(other, q)).max() > tolerance):
            return False
    return True


def with_file_limits(arm: ArmModel, file_arm: ArmModel, *, source: str) -> ArmModel:
    """
    Return ``arm`` with, per joint the file arm shares, the tighter limits of the two.

    :raises ConfigError: the position ranges of a joint do not overlap.
    """
    velocity, acceleration = arm.velocity_limit.copy(), arm.acceleration_limit.copy()
    lower, upper = arm.position_lower.copy(), arm.position_upper.copy()
    for i, name in enumerate(arm.joint_names):
        if name not in file_arm.joint_names:
            continue
        j = file_arm.joint_names.index(name)
        velocity[i] = min(velocity[i], file_arm.velocity_limit[j])
        acceleration[i] = min(acceleration[i], file_arm.acceleration_limit[j])
        lower[i] = max(lower[i], file_arm.position_lower[j])
        upper[i] = min(upper[i], file_arm.position_upper[j])
    try:
        return arm.with_limits(velocity=velocity, acceleration=acceleration, lower=lower,
                               upper=upper)
    except ConfigError as exc:
        raise ConfigError(exc.field, f'{exc.problem} (the URDF and the arm file together)',
                          source=source) from None


def arm_values(arm: ArmModel, source_label: str) -> dict:
    """Return the diagnostic values that say which arm and tip are in use."""
    dh = arm.convention != URDF
    return {'arm_source': source_label, 'arm': arm.name, 'arm_joints': arm.n_joints,
            'joint_names': list(arm.joint_names),
            'base_link': arm.base_link or 'base frame (DH)',
            'tip_link': (f'tool {np.round(arm.tool, 6).tolist()} m in the last DH frame'
                         if dh else arm.tip_link)}


def scenario_arm_path(scenario_path: Path) -> Path:
    """
    Return the arm file a scenario YAML names (``arm``, relative to the scenario).

    :raises ConfigError: the scenario cannot be read or names no arm file.
    """
    data = load_yaml_mapping(scenario_path)
    arm = data.get('arm')
    if not isinstance(arm, str) or not arm:
        raise ConfigError('arm', 'must be a path to an arm file', source=str(scenario_path))
    return scenario_path.parent / arm


def arm_file_urdf(arm_path: Path, arm: ArmModel) -> str:
    """
    Return the URDF text of an arm file: the URDF itself, or the export of a DH arm.

    :param arm_path: a URDF, a YAML file with a ``urdf:`` key, or a DH YAML file.
    :param arm: the model loaded from it (exported when it is a DH arm).
    :raises ConfigError: the URDF cannot be read, or the DH arm cannot be exported.
    """
    urdf_path = None
    if arm_path.suffix.lower() in URDF_SUFFIXES:
        urdf_path = arm_path
    elif arm.convention == URDF:
        urdf_path = arm_path.parent / load_yaml_mapping(arm_path)['urdf']
    if urdf_path is None:
        from fault_tolerant_planner.core.urdf_export import arm_to_urdf
        return arm_to_urdf(arm)
    try:
        return urdf_path.read_text(encoding='utf-8')
    except OSError as exc:
        raise ConfigError('file', f'cannot read ({exc.strerror or exc})',
                          source=str(urdf_path)) from None
