"""
A serial revolute chain read from a URDF, as an :class:`ArmModel` in the general link form.

The URDF is parsed by ``urdf_parser_py`` (the parser ROS itself ships); this module only walks
the parsed tree. The chain runs from ``base_link`` down to ``tip_link``. Along it:

* ``revolute`` and ``continuous`` joints are the arm's joints, in order from the base;
* ``fixed`` joints fold into the link transforms: with the URDF's frame rule
  ``T_child = T_parent Origin(xyz, rpy) Rot(axis, q)``,
  ``Origin = Trans(xyz) Rz(y) Ry(p) Rx(r)``, joint i gets B_i = (fixed origins since the
  previous arm joint) Origin_i, k_i = axis / |axis|, and the last joint
  F_n = (fixed origins up to the tip), every other F_i = I (the model then keeps these
  links z-aligned, see :mod:`link_table`);
* ``prismatic``, ``floating``, ``planar`` joints and ``<mimic>`` joints are refused by name.

Joint position limits (``lower``, ``upper``; none for continuous joints) and speed limits
(``velocity``) come from ``<limit>``; a URDF carries no acceleration limits. Lengths m, angles
rad. Every problem raises :class:`ConfigError` with one line that names the file and the link
or joint at fault.
"""

from contextlib import contextmanager
from pathlib import Path

from fault_tolerant_planner.core.arm_model import ArmModel, Convention
from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.core.link_table import LinkTable
import numpy as np

MIN_JOINTS = 4
"""Fewest arm joints: after one lock, a 3-D task still needs a redundant chain."""

ARM_JOINT_TYPES = ('revolute', 'continuous')


def origin_transform(xyz: list[float] | None, rpy: list[float] | None) -> np.ndarray:
    """
    Homogeneous transform of a URDF ``<origin>``: Trans(xyz) Rz(yaw) Ry(pitch) Rx(roll).

    :param xyz: translation, shape (3,), m (None: zero).
    :param rpy: fixed-axis roll, pitch, yaw, shape (3,), rad (None: zero).
    :return: shape (4, 4).
    """
    roll, pitch, yaw = [0.0, 0.0, 0.0] if rpy is None else rpy
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    matrix = np.eye(4)
    matrix[:3, :3] = [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                      [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                      [-sp, cp * sr, cp * cr]]
    if xyz is not None:
        matrix[:3, 3] = xyz
    return matrix


@contextmanager
def _quiet_parser(warnings: list[str]):
    """Collect the parser's warnings (unknown tags such as ``<gazebo>``) instead of printing."""
    from urdf_parser_py.xml_reflection import core
    previous = core.on_error
    core.on_error = warnings.append
    try:
        yield
    finally:
        core.on_error = previous


def parse_urdf(text: str, *, source: str = '<urdf>'):
    """
    Parse URDF XML text with ``urdf_parser_py``.

    :return: the parsed ``urdf_parser_py.urdf.Robot``.
    :raises ConfigError: the text is not a URDF, or still holds xacro macros.
    """
    from urdf_parser_py.urdf import URDF as Parser
    if '<xacro:' in text:
        raise ConfigError('urdf', 'holds xacro macros: expand it first '
                          '(xacro FILE.xacro > FILE.urdf)', source=source)
    warnings: list[str] = []
    try:
        with _quiet_parser(warnings):
            robot = Parser.from_xml_string(text.encode('utf-8'))
    except Exception as exc:  # noqa: B902 - the parser raises many kinds; report any as one line
        detail = ' '.join(str(exc).split()) or type(exc).__name__
        raise ConfigError('urdf', f'does not parse: {detail}', source=source) from None
    return robot


def _chain_joints(robot, base: str, tip: str, source: str) -> list:
    """Return the URDF joints from ``base`` down to ``tip``, in order from the base."""
    chain, link = [], tip
    while link != base:
        if link not in robot.parent_map:
            raise ConfigError('tip_link', f'{tip!r} is not below base link {base!r} (links '
                              f'below it: {_names(_descendants(robot, base))})', source=source)
        joint_name, link = robot.parent_map[link]
        chain.append(robot.joint_map[joint_name])
    return chain[::-1]


def _descendants(robot, link: str) -> list[str]:
    found, stack = [], [link]
    while stack:
        for _, child in robot.child_map.get(stack.pop(), []):
            found.append(child)
            stack.append(child)
    return found


def _names(names: list[str]) -> str:
    return ', '.join(repr(name) for name in names) if names else 'none'


def _default_base(robot, source: str) -> str:
    roots = [name for name in robot.link_map if name not in robot.parent_map]
    if len(roots) != 1:
        raise ConfigError('base_link', f'the URDF has {len(roots)} root links '
                          f'({_names(roots)}): give the base link', source=source)
    return roots[0]


def _leaves(robot, base: str, types: tuple[str, ...] | None) -> list[str]:
    """Leaf links below ``base`` through joints of ``types`` (None: any), sorted."""
    leaves, stack = [], [base]
    while stack:
        link = stack.pop()
        children = [child for joint, child in robot.child_map.get(link, [])
                    if types is None or robot.joint_map[joint].type in types]
        if not children and link != base:
            leaves.append(link)
        stack.extend(children)
    return sorted(leaves)


def _default_tip(robot, base: str, source: str) -> str:
    """
    Return the only leaf link below ``base``.

    Among several leaves, the only one reached through revolute, continuous and fixed joints
    alone (a hand's finger links hang on prismatic joints) is taken.
    """
    leaves = _leaves(robot, base, None)
    if len(leaves) == 1:
        return leaves[0]
    arm_leaves = _leaves(robot, base, ARM_JOINT_TYPES + ('fixed',))
    if len(arm_leaves) == 1:
        return arm_leaves[0]
    candidates = arm_leaves if len(arm_leaves) > 1 else leaves
    raise ConfigError('tip_link', f'ambiguous: {len(candidates)} candidate tip links below '
                      f'{base!r} ({_names(candidates)}): give the tip link', source=source)


def _check_link(robot, role: str, name: str, source: str) -> None:
    if name not in robot.link_map:
        raise ConfigError(role, f'no link {name!r} in the URDF (links: '
                          f'{_names(list(robot.link_map))})', source=source)


def _joint_limits(joint, source: str) -> tuple[float, float, float]:
    """Lower and upper position (rad, +-inf for continuous) and speed limit (rad/s)."""
    field = f'joint {joint.name!r}'
    limit = joint.limit
    if limit is None or limit.velocity is None:
        raise ConfigError(field, 'missing <limit velocity=...> (rad/s)', source=source)
    if not limit.velocity > 0 or not np.isfinite(limit.velocity):
        raise ConfigError(field, f'<limit velocity> must be > 0, got {limit.velocity}',
                          source=source)
    if joint.type == 'continuous':
        return -np.inf, np.inf, float(limit.velocity)
    lower, upper = limit.lower, limit.upper
    if lower is None or upper is None or not lower < upper:
        raise ConfigError(field, f'revolute joint needs <limit lower < upper> (rad), got '
                          f'lower={lower}, upper={upper}', source=source)
    return float(lower), float(upper), float(limit.velocity)


def _unit_axis(joint, source: str) -> np.ndarray:
    axis = np.array([1.0, 0.0, 0.0] if joint.axis is None else joint.axis, dtype=float)
    norm = float(np.linalg.norm(axis))
    if axis.shape != (3,) or not np.isfinite(norm) or norm < 1e-12:
        raise ConfigError(f'joint {joint.name!r}', f'axis {joint.axis} is not a direction',
                          source=source)
    return axis / norm


def arm_from_urdf_robot(robot, *, base_link: str | None = None, tip_link: str | None = None,
                        source: str = '<urdf>') -> ArmModel:
    """
    Build the :class:`ArmModel` of the chain ``base_link`` -> ``tip_link`` of a parsed URDF.

    :param robot: a ``urdf_parser_py.urdf.Robot``.
    :param base_link: link the chain starts from (default: the root link).
    :param tip_link: link whose origin is the end-effector (default: the only leaf below the
        base through revolute, continuous and fixed joints).
    :raises ConfigError: unknown, ambiguous or unconnected links, an unsupported joint, fewer
        than :data:`MIN_JOINTS` arm joints, or missing limits.
    """
    base = base_link if base_link is not None else _default_base(robot, source)
    _check_link(robot, 'base_link', base, source)
    tip = tip_link if tip_link is not None else _default_tip(robot, base, source)
    _check_link(robot, 'tip_link', tip, source)
    names, before, axes, limits = [], [], [], []
    fixed = np.eye(4)
    for joint in _chain_joints(robot, base, tip, source):
        origin = (np.eye(4) if joint.origin is None
                  else origin_transform(joint.origin.xyz, joint.origin.rpy))
        if joint.type == 'fixed':
            fixed = fixed @ origin
            continue
        if joint.type not in ARM_JOINT_TYPES:
            hint = (f'; start the chain below it (base link {joint.child!r})'
                    if not names and joint.type in ('floating', 'planar') else '')
            raise ConfigError(f'joint {joint.name!r}', f'type {joint.type!r} is not supported '
                              f'(only revolute, continuous and fixed joints){hint}',
                              source=source)
        if joint.mimic is not None:
            raise ConfigError(f'joint {joint.name!r}', f'mimics {joint.mimic.joint!r}: mimic '
                              'joints are not supported', source=source)
        names.append(joint.name)
        before.append(fixed @ origin)
        axes.append(_unit_axis(joint, source))
        limits.append(_joint_limits(joint, source))
        fixed = np.eye(4)
    if len(names) < MIN_JOINTS:
        raise ConfigError('joints', f'the chain {base!r} -> {tip!r} has {len(names)} revolute '
                          f'joints ({_names(names)}); at least {MIN_JOINTS} are needed so that '
                          'a 3-D task stays redundant after a lock', source=source)
    after = np.broadcast_to(np.eye(4), (len(names), 4, 4)).copy()
    after[-1] = fixed
    lower, upper, velocity = (np.array(v) for v in zip(*limits))
    try:
        return ArmModel(name=robot.name or Path(source).stem, convention=Convention.URDF,
                        joint_names=tuple(names),
                        links=LinkTable(before=np.array(before), axes=np.array(axes),
                                        after=after),
                        velocity_limit=velocity, position_lower=lower, position_upper=upper,
                        base_link=base, tip_link=tip)
    except ConfigError as exc:
        raise ConfigError(exc.field, exc.problem, source=source) from None


def arm_from_urdf_string(text: str, *, base_link: str | None = None,
                         tip_link: str | None = None, source: str = '<urdf>') -> ArmModel:
    """Parse URDF text (as on ``robot_description``) and build its :class:`ArmModel`."""
    robot = parse_urdf(text, source=source)
    return arm_from_urdf_robot(robot, base_link=base_link, tip_link=tip_link, source=source)


def load_urdf_arm(path: str | Path, *, base_link: str | None = None,
                  tip_link: str | None = None) -> ArmModel:
    """Load the :class:`ArmModel` of a URDF file (``.urdf``, or ``.xacro`` already expanded)."""
    source = str(path)
    try:
        text = Path(path).read_text(encoding='utf-8')
    except OSError as exc:
        raise ConfigError('file', f'cannot read ({exc.strerror or exc})', source=source) from exc
    return arm_from_urdf_string(text, base_link=base_link, tip_link=tip_link, source=source)
