"""
A planning scenario: arm, start configuration, straight-line task, lock and search settings.

Loaded from YAML (see ``config/scenario_4_2.yaml``). Angles of the start configuration are given
with their unit in the key (``start_configuration_deg`` or ``start_configuration_rad``), as a
list in the arm's joint order or as a mapping ``{joint name: angle}`` naming every joint once
(``config/scenario_panda.yaml``); every other quantity is SI (m, s, rad).

The arm's limits (from its DH YAML or URDF ``<limit>`` tags) may be overridden by an optional
``limits`` mapping, applied with :meth:`ArmModel.with_limits`; each field is one value for
every joint, or a mapping ``{joint name: value}`` for some joints (the others keep the arm's)::

    limits:
      velocity_limit: 1.0                          # rad/s, > 0 (eq. 12)
      acceleration_limit: {panda_joint4: 5.0}      # rad/s^2, > 0 (eq. 12)
      position_limits_deg: {panda_joint4: [-170.0, -10.0]}   # [lower, upper]

``position_limits_deg`` (or ``position_limits_rad``, not both) gives a pair [lower, upper] per
joint, or one pair for all; ``null`` for one side keeps the arm's. Unknown fields or joint
names, values <= 0 and lower >= upper are rejected with a :class:`ConfigError` naming the
field (e.g. ``limits.position_limits_deg.panda_joint4``). Position limits are checked offline
(:mod:`verification`) and enforced online (:mod:`safe_command`); a start configuration outside
them is rejected.

The loader rejects what no c(t) can fix, naming it (:class:`InfeasibleScenarioError`): a
target beyond the arm's reach (the sum of its link lengths sqrt(a_i^2 + d_i^2) and the tool
offset), a blend longer than half the duration, and a task whose lock-free run with c = 0
already breaks eq. (12), a joint position limit, the position threshold of eq. (26) or meets a
singular Jacobian (which joint or axis, when and by how much).
"""

from dataclasses import dataclass
import hashlib
import json
from pathlib import Path

from fault_tolerant_planner.core.arm_file import load_arm_model
from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.config_fields import (
    as_float, as_vector, load_yaml_mapping, require)
from fault_tolerant_planner.core.errors import ConfigError, InfeasibleScenarioError
from fault_tolerant_planner.core.kinematics import forward_kinematics
from fault_tolerant_planner.core.path import straight_line_path, TaskPath
import numpy as np


@dataclass(frozen=True)
class CSearch:
    """Grid of c for the search of Section 3.2, rad^2/(m^3 s)."""

    minimum: float
    maximum: float
    step: float

    def grid(self) -> np.ndarray:
        """Return the grid values, always including 0 when 0 is in range, shape (G,)."""
        count = int(np.floor((self.maximum - self.minimum) / self.step + 1e-9)) + 1
        values = self.minimum + self.step * np.arange(count)
        if self.minimum <= 0.0 <= self.maximum:
            values[np.argmin(np.abs(values))] = 0.0
        return values


@dataclass(frozen=True)
class Sampling:
    """Settings of the a-priori sampling and fit of Section 3.3."""

    failure_times: int = 40
    polynomial_order: int = 5
    fit_threshold: float = 1e-2


@dataclass(frozen=True)
class Scenario:
    """
    Everything a run needs besides c.

    :ivar start_configuration: q_0, shape (n,), rad.
    :ivar target_position: end point of the line, shape (3,), m.
    :ivar duration: task time T, s.  :ivar blend_time: t_a, s.  :ivar control_interval: dt, s.
    :ivar lock_joint: name of the joint that locks.  :ivar lock_time: t_f, s.
    :ivar position_threshold: l of eq. (26), shape (3,), m.
    """

    name: str
    arm: ArmModel
    start_configuration: np.ndarray
    target_position: np.ndarray
    duration: float
    blend_time: float
    control_interval: float
    lock_joint: str
    lock_time: float
    position_threshold: np.ndarray
    c_search: CSearch
    sampling: Sampling

    @property
    def lock_index(self) -> int:
        """0-based index of the locking joint."""
        return self.arm.joint_index(self.lock_joint)

    @property
    def lock_step(self) -> int:
        """Step f of the lock, t_f = f dt."""
        return int(round(self.lock_time / self.control_interval))

    def path(self) -> TaskPath:
        """Return the sampled straight-line task path from the start's end-effector point."""
        start = forward_kinematics(self.arm, self.start_configuration)
        return straight_line_path(start, self.target_position, duration=self.duration,
                                  blend=self.blend_time, dt=self.control_interval)

    def path_fingerprint(self) -> str:
        """Short digest of the arm, start, target and timing, to tie c(t) files to them."""
        payload = {
            'arm': self.arm.fingerprint(),
            'start': np.round(self.start_configuration, 9).tolist(),
            'target': np.round(self.target_position, 9).tolist(),
            'timing': [self.duration, self.blend_time, self.control_interval],
        }
        return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:16]


def _start_configuration(data: dict, arm: ArmModel, source: str) -> np.ndarray:
    """Return q_0 (rad) from a list in joint order or a {joint name: angle} mapping."""
    has_deg, has_rad = 'start_configuration_deg' in data, 'start_configuration_rad' in data
    if has_deg == has_rad:
        raise ConfigError('start_configuration_deg',
                          'give exactly one of start_configuration_deg, start_configuration_rad',
                          source=source)
    key = 'start_configuration_deg' if has_deg else 'start_configuration_rad'
    value, names = data[key], arm.joint_names
    if isinstance(value, dict):
        missing = [name for name in names if name not in value]
        unknown = [str(name) for name in value if name not in names]
        if missing or unknown:
            problems = ([f'missing joints {missing}'] if missing else []) + (
                [f'unknown joints {unknown}'] if unknown else [])
            raise ConfigError(key, f"{'; '.join(problems)}; the arm has {names}", source=source)
        values = np.array([as_float(value[name], f'{key}.{name}', source=source)
                           for name in names])
    else:
        values = as_vector(value, key, arm.n_joints, source=source)
    q0 = np.deg2rad(values) if has_deg else values
    for j, name in enumerate(names):
        lower, upper = arm.position_lower[j], arm.position_upper[j]
        if not lower <= q0[j] <= upper:
            shown = np.rad2deg if has_deg else (lambda angle: angle)
            raise ConfigError(key, f'{name} = {shown(q0[j]):.6g} is outside its position limits '
                              f'[{shown(lower):.6g}, {shown(upper):.6g}]', source=source)
    return q0


_LIMIT_FIELDS = ('velocity_limit', 'acceleration_limit', 'position_limits_deg',
                 'position_limits_rad')


def _per_joint(value: object, field: str, arm: ArmModel, source: str) -> dict:
    """Return {joint index: value} from one value for all or a {joint name: value} mapping."""
    if not isinstance(value, dict):
        return {j: value for j in range(arm.n_joints)}
    unknown = [str(name) for name in value if name not in arm.joint_names]
    if unknown:
        raise ConfigError(f'{field}.{unknown[0]}', f'unknown joint {unknown[0]!r}; the arm '
                          f'has {arm.joint_names}', source=source)
    if not value:
        raise ConfigError(field, 'must name at least one joint', source=source)
    return {arm.joint_index(name): item for name, item in value.items()}


def apply_limit_overrides(arm: ArmModel, data: object, *, source: str = '<scenario>'
                          ) -> ArmModel:
    """
    Return ``arm`` with the limits of a scenario's ``limits`` mapping (see the module text).

    :param data: the parsed ``limits`` value (None: no override).
    :raises ConfigError: naming the field (``limits.<field>[.<joint>]``) at fault.
    """
    if data is None:
        return arm
    if not isinstance(data, dict):
        raise ConfigError('limits', f'must be a mapping of {_LIMIT_FIELDS}', source=source)
    for key in data:
        if key not in _LIMIT_FIELDS:
            raise ConfigError(f'limits.{key}', f'unknown field; expected one of {_LIMIT_FIELDS}',
                              source=source)
    if 'position_limits_deg' in data and 'position_limits_rad' in data:
        raise ConfigError('limits.position_limits_deg', 'give position_limits_deg or '
                          'position_limits_rad, not both', source=source)
    changes = {}
    for key, name in (('velocity_limit', 'velocity'), ('acceleration_limit', 'acceleration')):
        if key in data:
            field = f'limits.{key}'
            value = getattr(arm, key).copy()
            for j, item in _per_joint(data[key], field, arm, source).items():
                where = field if not isinstance(data[key], dict) else \
                    f'{field}.{arm.joint_names[j]}'
                value[j] = as_float(item, where, source=source, minimum=0.0,
                                    exclusive_minimum=True)
            changes[name] = value
    for key in ('position_limits_deg', 'position_limits_rad'):
        if key in data:
            changes.update(_position_overrides(arm, data[key], f'limits.{key}', source))
    try:
        return arm.with_limits(**changes)
    except ConfigError as exc:
        raise ConfigError(f'limits.{exc.field}', exc.problem, source=source) from None


def _position_overrides(arm: ArmModel, value: object, field: str, source: str) -> dict:
    """Return the lower and upper limits (rad) after the [lower, upper] pairs of ``value``."""
    lower, upper = arm.position_lower.copy(), arm.position_upper.copy()
    to_rad = np.deg2rad if field.endswith('_deg') else float
    for j, pair in _per_joint(value, field, arm, source).items():
        where = field if not isinstance(value, dict) else f'{field}.{arm.joint_names[j]}'
        if not isinstance(pair, (list, tuple)) or len(pair) != 2:
            raise ConfigError(where, f'must be a pair [lower, upper] (null keeps the limit of '
                              f'the arm), got {pair!r}', source=source)
        if pair[0] is not None:
            lower[j] = to_rad(as_float(pair[0], f'{where}[0]', source=source))
        if pair[1] is not None:
            upper[j] = to_rad(as_float(pair[1], f'{where}[1]', source=source))
        if not lower[j] < upper[j]:
            shown, unit = (np.rad2deg, 'deg') if field.endswith('_deg') else (float, 'rad')
            raise ConfigError(where, f'lower {shown(lower[j]):.6g} {unit} must be below upper '
                              f'{shown(upper[j]):.6g} {unit}', source=source)
    return {'lower': lower, 'upper': upper}


def scenario_from_dict(data: dict, *, base_dir: Path, source: str = '<scenario>',
                       arm: ArmModel | None = None, check_task: bool = True) -> Scenario:
    """
    Build a :class:`Scenario` from a parsed mapping; ``arm`` overrides the ``arm`` file.

    :param check_task: reject a task no c(t) can fix (:func:`check_task_feasible`); False
        only to study such a task.
    """
    if arm is None:
        arm_file = require(data, 'arm', source=source)
        if not isinstance(arm_file, str):
            raise ConfigError('arm', 'must be a path to an arm model YAML file', source=source)
        arm = load_arm_model(base_dir / arm_file)
    arm = apply_limit_overrides(arm, data.get('limits'), source=source)
    duration = as_float(require(data, 'duration', source=source), 'duration', source=source,
                        minimum=0.0, exclusive_minimum=True)
    dt = as_float(require(data, 'control_interval', source=source), 'control_interval',
                  source=source, minimum=0.0, exclusive_minimum=True)
    blend = as_float(require(data, 'blend_time', source=source), 'blend_time', source=source,
                     minimum=0.0, exclusive_minimum=True)
    lock = require(data, 'lock', source=source)
    if not isinstance(lock, dict):
        raise ConfigError('lock', 'must be a mapping {joint, time}', source=source)
    lock_joint = require(lock, 'joint', 'lock.', source)
    if lock_joint not in arm.joint_names:
        raise ConfigError('lock.joint', f'unknown joint {lock_joint!r}; the arm has '
                          f'{arm.joint_names}', source=source)
    lock_time = as_float(require(lock, 'time', 'lock.', source), 'lock.time', source=source,
                         minimum=0.0)
    if lock_time > duration:
        raise ConfigError('lock.time', f'{lock_time} s is after the task end {duration} s',
                          source=source)
    search = data.get('c_search', {'min': -2e-3, 'max': 2e-3, 'step': 1e-5})
    if not isinstance(search, dict):
        raise ConfigError('c_search', 'must be a mapping {min, max, step}', source=source)
    c_search = CSearch(
        minimum=as_float(require(search, 'min', 'c_search.', source), 'c_search.min',
                         source=source),
        maximum=as_float(require(search, 'max', 'c_search.', source), 'c_search.max',
                         source=source),
        step=as_float(require(search, 'step', 'c_search.', source), 'c_search.step',
                      source=source, minimum=0.0, exclusive_minimum=True))
    if c_search.maximum <= c_search.minimum:
        raise ConfigError('c_search.max', 'must be greater than c_search.min', source=source)
    sampling_data = data.get('sampling', {})
    if not isinstance(sampling_data, dict):
        raise ConfigError('sampling', 'must be a mapping', source=source)
    sampling = Sampling(
        failure_times=_positive_int(sampling_data.get('failure_times', 40),
                                    'sampling.failure_times', source),
        polynomial_order=_positive_int(sampling_data.get('polynomial_order', 5),
                                       'sampling.polynomial_order', source),
        fit_threshold=as_float(sampling_data.get('fit_threshold', 1e-2),
                               'sampling.fit_threshold', source=source, minimum=0.0))
    target = as_vector(require(data, 'target_position', source=source), 'target_position', 3,
                       source=source)
    threshold = as_vector(data.get('position_threshold', [0.01, 0.01, 0.01]),
                          'position_threshold', 3, source=source)
    if np.any(threshold <= 0):
        raise ConfigError('position_threshold', 'must be > 0 m on every axis', source=source)
    scenario = Scenario(
        name=str(data.get('name', Path(source).stem)), arm=arm,
        start_configuration=_start_configuration(data, arm, source), target_position=target,
        duration=duration, blend_time=blend, control_interval=dt, lock_joint=lock_joint,
        lock_time=lock_time, position_threshold=threshold, c_search=c_search,
        sampling=sampling)
    try:
        scenario.path()
    except ConfigError as exc:
        raise ConfigError(exc.field, exc.problem, source=source) from None
    if check_task:
        check_task_feasible(scenario, source=source)
    return scenario


def check_task_feasible(scenario: Scenario, *, source: str | None = None) -> None:
    """
    Reject a task no c(t) can fix: target out of reach, c = 0 lock-free run over a limit.

    :raises InfeasibleScenarioError: naming the field (``target_position`` for reach and
        singularity, ``path`` for a limit of the c = 0 run) and what breaks, where, by how
        much.
    """
    from fault_tolerant_planner.core.verification import check_run
    from fault_tolerant_planner.core.trajectory import simulate
    arm = scenario.arm
    reach = arm.reach
    distance = float(np.linalg.norm(scenario.target_position))
    if distance > reach:
        raise InfeasibleScenarioError(
            'target_position', f"{distance:.4g} m from the base, beyond the arm's reach of "
            f'{reach:.4g} m', source=source)
    path = scenario.path()
    run = simulate(arm, path, scenario.start_configuration, 0.0)
    check = check_run(arm, path, run.qd, run.deviation, scenario.position_threshold,
                      q0=scenario.start_configuration)
    if not check.ok:
        worst = check.violations[0]
        if worst.check == 'singular':
            raise InfeasibleScenarioError(
                'target_position', f'the straight line to it is singular for the arm with '
                f'c = 0 ({worst.message})', source=source)
        raise InfeasibleScenarioError(
            'path', f'with c = 0 the task already breaks a limit, no c(t) can be trusted to '
            f'fix it: {check.summary}', source=source)


def _positive_int(value: object, field: str, source: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ConfigError(field, f'must be a whole number >= 1, got {value!r}', source=source)
    return value


def load_scenario(path: str | Path, *, arm: ArmModel | None = None,
                  check_task: bool = True) -> Scenario:
    """
    Load a scenario YAML file; its ``arm`` path is relative to the file.

    :param check_task: see :func:`scenario_from_dict`.
    """
    path = Path(path)
    return scenario_from_dict(load_yaml_mapping(path), base_dir=path.parent, source=str(path),
                              arm=arm, check_task=check_task)
