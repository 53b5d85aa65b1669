"""Serial revolute arm described as data: a Denavit-Hartenberg table in SI units.

Two conventions are supported and the model says which one it holds:

* ``standard`` (Denavit-Hartenberg 1955, Spong): row i is (theta_i, d_i, a_i, alpha_i) and
  ``A_i = Rz(theta_i + q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``; joint i turns about z_{i-1}.
* ``modified`` (Craig): row i is (theta_i, d_i, a_{i-1}, alpha_{i-1}) and
  ``A_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i + q_i) Tz(d_i)``; joint i turns about z_i.

theta_i is a constant offset added to the joint angle q_i. The end-effector point is ``tool``
expressed in the last frame.
"""

from dataclasses import dataclass, field
import hashlib
import json
from pathlib import Path

import numpy as np

from fault_tolerant_planner.core.config_fields import (
    as_float, as_vector, load_yaml_mapping, require)
from fault_tolerant_planner.core.errors import ConfigError

CONVENTIONS = ('standard', 'modified')


@dataclass(frozen=True)
class ArmModel:
    """A serial arm of n revolute joints.

    :ivar name: model name.
    :ivar convention: ``'standard'`` or ``'modified'`` DH.
    :ivar joint_names: n joint names, in kinematic order.
    :ivar theta: joint angle offsets, shape (n,), rad.
    :ivar d: link offsets, shape (n,), m.
    :ivar a: link lengths, shape (n,), m.
    :ivar alpha: link twists, shape (n,), rad.
    :ivar tool: end-effector point in the last frame, shape (3,), m.
    :ivar velocity_limit: joint speed limits of eq. (12), shape (n,), rad/s.
    :ivar acceleration_limit: joint acceleration limits of eq. (12), shape (n,), rad/s^2.
    """

    name: str
    convention: str
    joint_names: tuple[str, ...]
    theta: np.ndarray
    d: np.ndarray
    a: np.ndarray
    alpha: np.ndarray
    tool: np.ndarray = field(default_factory=lambda: np.zeros(3))
    velocity_limit: np.ndarray | None = None
    acceleration_limit: np.ndarray | None = None

    def __post_init__(self) -> None:
        """Check shapes and values; fill unlimited limits with inf."""
        n = len(self.joint_names)
        if self.convention not in CONVENTIONS:
            raise ConfigError('convention', f'must be one of {CONVENTIONS}')
        if n < 1:
            raise ConfigError('joints', 'at least one joint is needed')
        if len(set(self.joint_names)) != n:
            raise ConfigError('joints', f'joint names must be unique: {self.joint_names}')
        for key in ('theta', 'd', 'a', 'alpha'):
            value = np.asarray(getattr(self, key), dtype=float)
            if value.shape != (n,) or not np.all(np.isfinite(value)):
                raise ConfigError(key, f'must be {n} finite numbers')
            object.__setattr__(self, key, value)
        tool = np.asarray(self.tool, dtype=float)
        if tool.shape != (3,) or not np.all(np.isfinite(tool)):
            raise ConfigError('tool', 'must be 3 finite numbers (m)')
        object.__setattr__(self, 'tool', tool)
        for key in ('velocity_limit', 'acceleration_limit'):
            value = getattr(self, key)
            value = np.full(n, np.inf) if value is None else np.broadcast_to(
                np.asarray(value, dtype=float), (n,)).copy()
            if np.any(~(value > 0)):
                raise ConfigError(key, 'must be > 0')
            object.__setattr__(self, key, value)

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return len(self.joint_names)

    def joint_index(self, name: str) -> int:
        """Index of the joint called ``name``.

        :raises ConfigError: no joint has that name.
        """
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise ConfigError('joint', f'unknown joint {name!r}; the arm has {self.joint_names}'
                              ) from None

    def fingerprint(self) -> str:
        """Short SHA-256 digest of the kinematic data, to tie derived files to this arm."""
        payload = {
            'convention': self.convention, 'joint_names': list(self.joint_names),
            'theta': self.theta.round(12).tolist(), 'd': self.d.round(12).tolist(),
            'a': self.a.round(12).tolist(), 'alpha': self.alpha.round(12).tolist(),
            'tool': self.tool.round(12).tolist(),
        }
        text = json.dumps(payload, sort_keys=True).encode()
        return hashlib.sha256(text).hexdigest()[:16]


def arm_model_from_dict(data: dict, *, source: str | None = None) -> ArmModel:
    """Build an :class:`ArmModel` from a parsed YAML mapping (see ``config/ssrms_arm.yaml``).

    :raises ConfigError: naming the first missing or invalid field.
    """
    units = data.get('units', {'length': 'm', 'angle': 'rad'})
    if units != {'length': 'm', 'angle': 'rad'}:
        raise ConfigError('units', f'must be {{length: m, angle: rad}}, got {units!r}',
                          source=source)
    convention = require(data, 'convention', source=source)
    if convention not in CONVENTIONS:
        raise ConfigError('convention', f'must be one of {CONVENTIONS}, got {convention!r}',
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
    n = len(names)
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
    tool = as_vector(data.get('tool', [0.0, 0.0, 0.0]), 'tool', 3, source=source)
    try:
        return ArmModel(name=str(data.get('name', 'arm')), convention=convention,
                        joint_names=tuple(names), tool=tool, **columns, **limits)
    except ConfigError as exc:
        raise ConfigError(exc.field, exc.problem, source=source) from None


def load_arm_model(path: str | Path) -> ArmModel:
    """Load an arm model YAML file.

    :raises ConfigError: naming the file and the field at fault.
    """
    return arm_model_from_dict(load_yaml_mapping(path), source=str(path))
