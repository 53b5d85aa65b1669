"""
``ftplanner arm``: check an arm model before trusting a plan, or export it as a URDF.

Usage::

    ftplanner arm FILE [--base LINK] [--tip LINK] [--q Q1 ... Qn | --q-deg Q1 ... Qn]
                       [--json] [--urdf OUT.urdf]

``FILE`` is a DH YAML (``ssrms_arm.yaml``), a URDF (``.urdf``, or a ``.xacro`` already expanded)
or a YAML file naming a URDF (``urdf:``), a name in ``config/`` or a path. ``--base`` and
``--tip`` choose the URDF chain (default: the root link, and the only leaf below the base).

Printed: the chain (joint names, unit joint axes in the base frame at q, position limits in
rad, speed limits in rad/s) and, at q (default zeros; rad, or deg with ``--q-deg``), the tip
position p_e (m), the 3 x n position Jacobian J_P (m/rad) and w = sqrt(det(J_P J_P^T)) (m^3).
``--json`` prints one object with the keys ``joint_names``, ``position_m`` (3),
``jacobian`` (3 lists of n) and ``manipulability``, and also ``name``, ``convention``,
``base_link``, ``tip_link``, ``axes`` (n lists of 3), ``position_lower_rad``,
``position_upper_rad``, ``velocity_limit_rad_s`` (null for no limit) and ``q_rad``.
``--urdf OUT`` writes the model as a URDF (links, joints, limits, a stick-figure geometry).

Bad input (a URDF that does not parse, an unknown, ambiguous or unconnected tip, an
unsupported joint type, fewer than 4 joints, missing limits): one line naming the problem,
exit code 2.
"""

import argparse
import json
import math
from pathlib import Path

from fault_tolerant_planner.core.arm_file import load_arm_model
from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.core.kinematics import joint_frames, position_jacobian_from_frames
from fault_tolerant_planner.core.manipulability import manipulability
from fault_tolerant_planner.paths import config_file
import numpy as np


def _finite_or_none(values: np.ndarray) -> list[float | None]:
    return [float(v) if math.isfinite(v) else None for v in values]


def arm_summary(model: ArmModel, q: np.ndarray) -> dict:
    """
    Describe the chain of ``model`` and its kinematics at ``q``.

    :param q: joint angles, shape (n,), rad.
    :return: a JSON-ready mapping (see the module docstring for the keys).
    """
    frames = joint_frames(model, q)
    jacobian = position_jacobian_from_frames(frames)
    return {
        'name': model.name, 'convention': model.convention,
        'base_link': model.base_link, 'tip_link': model.tip_link,
        'joint_names': list(model.joint_names),
        'axes': frames.axes.tolist(),
        'position_lower_rad': _finite_or_none(model.position_lower),
        'position_upper_rad': _finite_or_none(model.position_upper),
        'velocity_limit_rad_s': _finite_or_none(model.velocity_limit),
        'q_rad': [float(v) for v in q],
        'position_m': frames.end_effector.tolist(),
        'jacobian': jacobian.tolist(),
        'manipulability': float(manipulability(jacobian)),
    }


def _limit(value: float | None) -> str:
    return 'none' if value is None else f'{value:+.4f}'


def format_summary(summary: dict) -> str:
    """Return the human-readable form of :func:`arm_summary`."""
    chain = (f" ({summary['base_link']} -> {summary['tip_link']})"
             if summary['base_link'] is not None else '')
    lines = [f"arm {summary['name']} [{summary['convention']}]{chain}: "
             f"{len(summary['joint_names'])} revolute joints",
             f"{'joint':<16} {'axis (base frame, at q)':<30} {'lower rad':>10} "
             f"{'upper rad':>10} {'speed rad/s':>11} {'q rad':>9}"]
    for i, name in enumerate(summary['joint_names']):
        axis = ' '.join(f'{v:+.4f}' for v in summary['axes'][i])
        speed = summary['velocity_limit_rad_s'][i]
        lines.append(f"{name:<16} {axis:<30} {_limit(summary['position_lower_rad'][i]):>10} "
                     f"{_limit(summary['position_upper_rad'][i]):>10} "
                     f"{'none' if speed is None else f'{speed:.4f}':>11} "
                     f"{summary['q_rad'][i]:+9.4f}")
    position = ' '.join(f'{v:+.6f}' for v in summary['position_m'])
    lines += [f'tip position p_e (m): {position}', 'position Jacobian J_P (m/rad):']
    lines += ['  ' + ' '.join(f'{v:+9.5f}' for v in row) for row in summary['jacobian']]
    lines.append(f"manipulability w = sqrt(det(J_P J_P^T)): {summary['manipulability']:.6g} "
                 'm^3')
    return '\n'.join(lines)


def configuration(model: ArmModel, *, q_rad: list[float] | None = None,
                  q_deg: list[float] | None = None) -> np.ndarray:
    """
    Return the joint angles from ``--q`` (rad) or ``--q-deg``; zeros when neither is given.

    :raises ConfigError: the count is not the arm's number of joints.
    """
    values = q_rad if q_rad is not None else q_deg
    if values is None:
        return np.zeros(model.n_joints)
    if len(values) != model.n_joints:
        raise ConfigError('q', f'needs {model.n_joints} joint angles '
                          f'({", ".join(model.joint_names)}), got {len(values)}')
    q = np.array(values, dtype=float)
    return q if q_rad is not None else np.deg2rad(q)


def run(args: argparse.Namespace) -> int:
    """Run ``ftplanner arm``; return the exit code."""
    from fault_tolerant_planner.core.urdf_export import arm_to_urdf
    model = load_arm_model(config_file(args.file), base_link=args.base, tip_link=args.tip)
    q = configuration(model, q_rad=args.q, q_deg=args.q_deg)
    summary = arm_summary(model, q)
    if args.urdf:
        Path(args.urdf).write_text(arm_to_urdf(model), encoding='utf-8')
    print(json.dumps(summary, indent=2) if args.json else format_summary(summary))
    if args.urdf and not args.json:
        print(f'wrote {args.urdf}')
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``arm`` subcommand on the ``ftplanner`` subparsers."""
    parser = subparsers.add_parser(
        'arm', help='print an arm model (DH YAML or URDF) at q; export it as a URDF',
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('file', help='arm file: DH YAML, URDF, or YAML naming a URDF '
                        '(a name in config/ or a path)')
    parser.add_argument('--base', metavar='LINK', help='URDF base link (default: the root)')
    parser.add_argument('--tip', metavar='LINK',
                        help='URDF tip link (default: the only leaf below the base)')
    angles = parser.add_mutually_exclusive_group()
    angles.add_argument('--q', nargs='+', type=float, metavar='Q',
                        help='joint angles, rad (default zeros)')
    angles.add_argument('--q-deg', nargs='+', type=float, metavar='Q',
                        help='joint angles, deg')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--urdf', metavar='OUT', help='write the model as a URDF file')
    parser.set_defaults(run=run)
    return parser
