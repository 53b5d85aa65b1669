"""
Serial revolute arm described as data: a DH table in SI units, or a chain read from a URDF.

Every model has the link form A_i(q_i) = B_i Rot(k_i, theta_i + q_i) F_i (see
:mod:`link_table`) with B_i, F_i constant transforms, k_i the unit joint axis and theta_i a
constant offset. Three conventions fill it:

* ``standard`` DH (Denavit-Hartenberg 1955, Spong): row i is (theta_i, d_i, a_i, alpha_i) and
  ``A_i = Rz(theta_i + q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``; joint i turns about z_{i-1}.
* ``modified`` DH (Craig): row i is (theta_i, d_i, a_{i-1}, alpha_{i-1}) and
  ``A_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i + q_i) Tz(d_i)``; joint i turns about z_i.
* ``urdf``: any links (B_i, k_i, F_i), kept in the z-aligned form A_i = B_i Rz(q_i) (joint i
  turns about z_i; :func:`link_table.align_links`), whatever form they are given in. From a
  URDF (:mod:`urdf_chain`) B_i holds the joint's ``<origin>`` and the fixed joints before it;
  the fixed joints after the last one end up in ``tool`` and ``tip_rotation``.

The end-effector point is ``tool`` expressed in the last frame, its orientation in that frame
``tip_rotation``. Arm files are DH YAML (``config/ssrms_arm.yaml``), a URDF (``.urdf``, or
``.xacro`` already expanded), or a YAML file with a ``urdf:`` key naming one (with
``base_link``, ``tip_link`` and limit overrides).
"""

from dataclasses import dataclass, field, replace
from enum import StrEnum
from functools import cached_property
import hashlib
import json

from fault_tolerant_planner.core.config_fields import (
    as_float, as_vector, require)
from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.core.link_table import align_links, dh_link_table, LinkTable
import numpy as np


class Convention(StrEnum):
    """How an arm's links are given (the ``convention`` of an arm file; see the module text)."""

    STANDARD = 'standard'
    """Standard DH (Spong): A_i = Rz(theta_i + q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)."""
    MODIFIED = 'modified'
    """Modified DH (Craig): A_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i + q_i) Tz(d_i)."""
    URDF = 'urdf'
    """General links (B_i, k_i, F_i), z-aligned, as read from a URDF."""


CONVENTIONS = (Convention.STANDARD, Convention.MODIFIED)   # the DH ones, as in DH YAML files
URDF = Convention.URDF   # short name kept for nodes.arm_source
URDF_SUFFIXES = ('.urdf', '.xacro')


@dataclass(frozen=True)
class ArmModel:
    """
    A serial arm of n revolute joints.

    :ivar name: model name.
    :ivar convention: standard or modified DH, or urdf (general links); a plain string
        naming one is turned into its :class:`Convention`.
    :ivar joint_names: n joint names, in kinematic order.
    :ivar theta: joint angle offsets, shape (n,), rad (zeros for ``urdf``).
    :ivar d: link offsets, shape (n,), m (DH only; None for ``urdf``).
    :ivar a: link lengths, shape (n,), m (DH only).
    :ivar alpha: link twists, shape (n,), rad (DH only).
    :ivar tool: end-effector point in the last frame, shape (3,), m.
    :ivar tip_rotation: end-effector orientation in the last frame, shape (3, 3).
    :ivar velocity_limit: joint speed limits of eq. (12), shape (n,), rad/s.
    :ivar acceleration_limit: joint acceleration limits of eq. (12), shape (n,), rad/s^2.
    :ivar position_lower: lower joint position limits, shape (n,), rad (-inf: none).
    :ivar position_upper: upper joint position limits, shape (n,), rad (inf: none).
    :ivar links: the link form, given for ``urdf`` only (kept z-aligned; DH models derive it).
    :ivar base_link: URDF link the chain starts from (None for DH).
    :ivar tip_link: URDF link whose origin is the end-effector (None for DH).
    """

    name: str
    convention: Convention
    joint_names: tuple[str, ...]
    theta: np.ndarray | None = None
    d: np.ndarray | None = None
    a: np.ndarray | None = None
    alpha: np.ndarray | None = None
    tool: np.ndarray = field(default_factory=lambda: np.zeros(3))
    tip_rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    velocity_limit: np.ndarray | None = None
    acceleration_limit: np.ndarray | None = None
    position_lower: np.ndarray | None = None
    position_upper: np.ndarray | None = None
    links: LinkTable | None = None
    base_link: str | None = None
    tip_link: str | None = None

    def __post_init__(self) -> None:
        """Check shapes and values; fill unlimited limits with inf."""
        object.__setattr__(self, 'joint_names', tuple(self.joint_names))
        n = len(self.joint_names)
        if self.convention not in tuple(Convention):
            raise ConfigError('convention', f'must be one of {_words(Convention)}')
        object.__setattr__(self, 'convention', Convention(self.convention))
        if n < 1:
            raise ConfigError('joints', 'at least one joint is needed')
        if len(set(self.joint_names)) != n:
            raise ConfigError('joints', f'joint names must be unique: {self.joint_names}')
        if self.convention == Convention.URDF:
            if not isinstance(self.links, LinkTable) or len(self.links.axes) != n:
                raise ConfigError('links', f'a urdf model needs a LinkTable of {n} joints')
            if self.theta is None:
                object.__setattr__(self, 'theta', np.zeros(n))
            keys = ('theta',)
        else:
            if self.links is not None:
                raise ConfigError('links', 'a DH model derives its links from the table')
            keys = ('theta', 'd', 'a', 'alpha')
        for key in keys:
            value = np.asarray(getattr(self, key), dtype=float)
            if value.shape != (n,) or not np.all(np.isfinite(value)):
                raise ConfigError(key, f'must be {n} finite numbers')
            object.__setattr__(self, key, value)
        tool = np.asarray(self.tool, dtype=float)
        if tool.shape != (3,) or not np.all(np.isfinite(tool)):
            raise ConfigError('tool', 'must be 3 finite numbers (m)')
        object.__setattr__(self, 'tool', tool)
        rotation = np.asarray(self.tip_rotation, dtype=float)
        if (rotation.shape != (3, 3) or not np.all(np.isfinite(rotation))
                or np.abs(rotation.T @ rotation - np.eye(3)).max() > 1e-9
                or np.linalg.det(rotation) < 0):
            raise ConfigError('tip_rotation', 'must be a rotation matrix')
        if self.convention == Convention.URDF:
            links, tool, rotation = align_links(self.links, tool, rotation)
            object.__setattr__(self, 'links', links)
            object.__setattr__(self, 'tool', tool)
        elif np.any(rotation != np.eye(3)):
            raise ConfigError('tip_rotation', 'a DH model ends in its last frame')
        object.__setattr__(self, 'tip_rotation', rotation)
        for key in ('velocity_limit', 'acceleration_limit'):
            value = getattr(self, key)
            value = np.full(n, np.inf) if value is None else np.broadcast_to(
                np.asarray(value, dtype=float), (n,)).copy()
            if np.any(~(value > 0)):
                raise ConfigError(key, 'must be > 0')
            object.__setattr__(self, key, value)
        for key, default in (('position_lower', -np.inf), ('position_upper', np.inf)):
            value = getattr(self, key)
            value = np.full(n, default) if value is None else np.broadcast_to(
                np.asarray(value, dtype=float), (n,)).copy()
            if np.any(np.isnan(value)):
                raise ConfigError(key, 'must be numbers')
            object.__setattr__(self, key, value)
        if np.any(~(self.position_lower < self.position_upper)):
            raise ConfigError('position_limits', 'each lower limit must be below its upper')

    @property
    def n_joints(self) -> int:
        """Return the number of joints n."""
        return len(self.joint_names)

    @cached_property
    def link_table(self) -> LinkTable:
        """Return the link form B_i, k_i, F_i of every joint (see the module docstring)."""
        if self.links is not None:
            return self.links
        return dh_link_table(self.convention == Convention.STANDARD, self.d, self.a, self.alpha)

    @property
    def reach(self) -> float:
        """
        Return an upper bound of the end-effector's distance from the base over all q, m.

        The chain is B_1 R_1 (F_1 B_2) R_2 ... R_n F_n tool with the rotations R_i fixing the
        origin, so |p_e| <= sum_i |t(F_{i-1} B_i)| + |t(F_n)| + |tool| (F_0 = I); for standard
        DH rows this is sum_i sqrt(a_i^2 + d_i^2) + |tool|.
        """
        table = self.link_table
        previous = np.concatenate([np.eye(4)[None], table.after[:-1]])
        segments = np.einsum('nij,nj->ni', previous, table.before[:, :, 3])[:, :3]
        return float(np.linalg.norm(segments, axis=1).sum()
                     + np.linalg.norm(table.after[-1, :3, 3]) + np.linalg.norm(self.tool))

    def joint_index(self, name: str) -> int:
        """
        Index of the joint called ``name``.

        :raises ConfigError: no joint has that name.
        """
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise ConfigError('joint', f'unknown joint {name!r}; the arm has {self.joint_names}'
                              ) from None

    def with_limits(self, *, velocity: np.ndarray | float | None = None,
                    acceleration: np.ndarray | float | None = None,
                    lower: np.ndarray | float | None = None,
                    upper: np.ndarray | float | None = None) -> 'ArmModel':
        """
        Return a copy with the given limits replaced (None keeps the model's).

        :param velocity: rad/s, scalar or shape (n,).  :param acceleration: rad/s^2.
        :param lower: rad.  :param upper: rad.
        """
        changes = {key: value for key, value in (
            ('velocity_limit', velocity), ('acceleration_limit', acceleration),
            ('position_lower', lower), ('position_upper', upper)) if value is not None}
        return replace(self, **changes)

    def fingerprint(self) -> str:
        """Short SHA-256 digest of the kinematic data, to tie derived files to this arm."""
        payload = {
            'convention': self.convention, 'joint_names': list(self.joint_names),
            'theta': self.theta.round(12).tolist(), 'tool': self.tool.round(12).tolist(),
        }
        if self.convention == Convention.URDF:
            payload.update(before=self.links.before.round(12).tolist(),
                           tip_rotation=self.tip_rotation.round(12).tolist())
        else:
            payload.update({key: getattr(self, key).round(12).tolist()
                            for key in ('d', 'a', 'alpha')})
        text = json.dumps(payload, sort_keys=True).encode()
        return hashlib.sha256(text).hexdigest()[:16]


def _words(conventions) -> tuple[str, ...]:
    """Return the words of ``conventions``, as error messages name them."""
    return tuple(c.value for c in conventions)


def limits_from_dict(data: dict, n: int, source: str | None) -> dict:
    """Read the optional ``velocity_limit`` and ``acceleration_limit`` (a number or n)."""
    limits = {}
    for key in ('velocity_limit', 'acceleration_limit'):
        value = data.get(key)
        if value is None:
            limits[key] = None
        elif isinstance(value, list):
            limits[key] = as_vector(value, key, n, source=source)
        else:
            limits[key] = as_float(value, key, source=source, minimum=0.0,
                                   exclusive_minimum=True)
    return limits


def arm_model_from_dict(data: dict, *, source: str | None = None) -> ArmModel:
    """
    Build a DH :class:`ArmModel` from a parsed YAML mapping (see ``config/ssrms_arm.yaml``).

    :raises ConfigError: naming the first missing or invalid field.
    """
    units = data.get('units', {'length': 'm', 'angle': 'rad'})
    if units != {'length': 'm', 'angle': 'rad'}:
        raise ConfigError('units', f'must be {{length: m, angle: rad}}, got {units!r}',
                          source=source)
    convention = require(data, 'convention', source=source)
    if convention not in CONVENTIONS:
        raise ConfigError('convention',
                          f'must be one of {_words(CONVENTIONS)}, got {convention!r}',
                          source=source)
    rows = require(data, 'joints', source=source)
    if not isinstance(rows, list) or not rows:
        raise ConfigError('joints', 'must be a non-empty list of DH rows', source=source)
    names, columns = [], {key: [] for key in ('theta', 'd', 'a', 'alpha')}
    for i, row in enumerate(rows):
        prefix = f'joints[{i}].'
        if not isinstance(row, dict):
            raise ConfigError(f'joints[{i}]', 'must be a mapping', source=source)
        name = require(row, 'name', prefix, source)
        if not isinstance(name, str) or not name:
            raise ConfigError(prefix + 'name', 'must be a non-empty string', source=source)
        names.append(name)
        for key in columns:
            columns[key].append(as_float(require(row, key, prefix, source), prefix + key,
                                         source=source))
    limits = limits_from_dict(data, len(names), source)
    tool = as_vector(data.get('tool', [0.0, 0.0, 0.0]), 'tool', 3, source=source)
    try:
        return ArmModel(name=str(data.get('name', 'arm')), convention=convention,
                        joint_names=tuple(names), tool=tool, **columns, **limits)
    except ConfigError as exc:
        raise ConfigError(exc.field, exc.problem, source=source) from None
