"""
Write an :class:`ArmModel` (a DH table or any other) as a URDF, with ``urdf_parser_py``.

With the link form A_i = B_i Rot(k_i, theta_i + q_i) F_i (see :mod:`arm_model`), URDF joint i
gets the origin O_i = F_{i-1} B_i Rot(k_i, theta_i) (F_0 = I) and the axis k_i, so that the
URDF's rule T_child = T_parent O_i Rot(k_i, q_i) rebuilds the chain; a fixed joint to the tip
link carries F_n Trans(tool). Joints with finite position limits are ``revolute``, the others
``continuous``; ``<limit velocity>`` is the model's speed limit (rad/s). URDF has no field for
acceleration limits, so they are not written.
"""

import math
from xml.etree import ElementTree

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.core.link_table import rotation_about, z_to_axis
import numpy as np


def rotation_to_rpy(rotation: np.ndarray) -> list[float]:
    """
    Return URDF roll, pitch, yaw (rad) with ``rotation = Rz(yaw) Ry(pitch) Rx(roll)``.

    :param rotation: rotation matrix, shape (3, 3). At pitch = +-pi/2, yaw is taken as 0.
    """
    r = np.asarray(rotation, dtype=float)
    cos_pitch = math.hypot(r[0, 0], r[1, 0])
    pitch = math.atan2(-r[2, 0], cos_pitch)
    if cos_pitch < 1e-12:
        return [math.atan2(-r[1, 2], r[1, 1]), pitch, 0.0]
    return [math.atan2(r[2, 1], r[2, 2]), pitch, math.atan2(r[1, 0], r[0, 0])]


def _pose(transform: np.ndarray):
    from urdf_parser_py.urdf import Pose
    return Pose(xyz=_clean(transform[:3, 3]), rpy=_clean(rotation_to_rpy(transform[:3, :3])))


def _clean(values: np.ndarray) -> list[float]:
    """Floats with exact zeros for round-off (|v| < 1e-15) and no negative zeros."""
    return [0.0 if abs(v) < 1e-15 else float(v) for v in values]


def _drop_unused_position_limits(element: ElementTree.Element) -> None:
    """Remove the parser's default lower/upper of continuous joints (which have none)."""
    for joint in element.iter('joint'):
        limit = joint.find('limit')
        if joint.get('type') == 'continuous' and limit is not None:
            limit.attrib.pop('lower', None)
            limit.attrib.pop('upper', None)


def _segment_visuals(end: np.ndarray, radius: float) -> list:
    """
    Return a sphere at a link's origin and a cylinder from there to ``end`` (m, link frame).

    For display only (``robot_state_publisher``, RViz, Foxglove): the arm drawn as a stick
    figure through its joint origins.
    """
    from urdf_parser_py.urdf import Cylinder, Pose, Sphere, Visual
    joint = Pose(xyz=[0.0, 0.0, 0.0], rpy=[0.0, 0.0, 0.0])
    visuals = [Visual(geometry=Sphere(radius=2.0 * radius), origin=joint)]
    length = float(np.linalg.norm(end))
    if length > 1e-9:
        turn = z_to_axis(end / length)
        visuals.append(Visual(geometry=Cylinder(radius=radius, length=length),
                              origin=Pose(xyz=_clean(end / 2.0),
                                          rpy=_clean(rotation_to_rpy(turn[:3, :3])))))
    return visuals


def arm_to_urdf(model: ArmModel, *, base_link: str = 'base_link', tip_link: str = 'tip_link',
                effort: float = 0.0) -> str:
    """
    Return the URDF XML of ``model``: links, joints, limits and a stick-figure geometry.

    The geometry (spheres at the joints, cylinders between them, radius 1 % of the reach) is
    for display; the kinematics do not read it.

    :param base_link: name of the link of the base frame.
    :param tip_link: name of the link whose origin is the end-effector point.
    :param effort: the ``<limit effort>`` written for every joint (N m; the model has none).
    :raises ConfigError: a joint has no finite speed limit (URDF requires one).
    """
    from urdf_parser_py.urdf import Joint, JointLimit, Link, Robot
    n = model.n_joints
    if not np.all(np.isfinite(model.velocity_limit)):
        raise ConfigError('velocity_limit', 'URDF needs a finite speed limit for every joint')
    table = model.link_table
    links = [base_link] + [f'link_{i + 1}' for i in range(n)] + [tip_link]
    if len(set(links)) != len(links):
        raise ConfigError('links', f'link names must be unique: {links}')
    origins = []
    previous_after = np.eye(4)
    for i in range(n):
        origins.append(previous_after @ table.before[i]
                       @ rotation_about(table.axes[i], float(model.theta[i])))
        previous_after = table.after[i]
    end = np.eye(4)
    end[:3, :3], end[:3, 3] = model.tip_rotation, model.tool
    tip = previous_after @ end
    radius = float(f'{max(0.005, 0.01 * model.reach):.2g}')
    robot = Robot(name=model.name)
    ends = [origin[:3, 3] for origin in origins[1:]] + [tip[:3, 3]]
    for i, name in enumerate(links):
        link = Link(name=name)
        if 1 <= i <= n:
            for visual in _segment_visuals(ends[i - 1], radius):
                link.add_aggregate('visual', visual)
        robot.add_link(link)
    for i, (name, origin) in enumerate(zip(model.joint_names, origins)):
        lower, upper = float(model.position_lower[i]), float(model.position_upper[i])
        bounded = math.isfinite(lower) and math.isfinite(upper)
        limit = JointLimit(effort=effort, velocity=float(model.velocity_limit[i]),
                           lower=lower if bounded else None, upper=upper if bounded else None)
        robot.add_joint(Joint(name=name, parent=links[i], child=links[i + 1],
                              joint_type='revolute' if bounded else 'continuous',
                              axis=_clean(table.axes[i]), origin=_pose(origin), limit=limit))
    robot.add_joint(Joint(name=f'{tip_link}_joint', parent=links[n], child=tip_link,
                          joint_type='fixed', origin=_pose(tip)))
    element = robot.to_xml()
    _drop_unused_position_limits(element)
    element.insert(0, ElementTree.Comment(
        f' {model.name}: exported by the ftplanner arm command from the arm model (fingerprint '
        f'{model.fingerprint()}). Lengths m, angles rad, speeds rad/s; effort limits unknown '
        f'(written as {effort:g}); acceleration limits are not part of URDF. '))
    ElementTree.indent(element, space='  ')
    return '<?xml version="1.0"?>\n' + ElementTree.tostring(element, encoding='unicode') + '\n'
