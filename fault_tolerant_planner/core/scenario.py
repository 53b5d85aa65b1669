"""
A planning scenario: arm, start configuration, straight-line task, lock and search settings.

Loaded from YAML (see ``config/scenario_4_2.yaml``). Angles of the start configuration are given
with their unit in the key (``start_configuration_deg`` or ``start_configuration_rad``); every
other quantity is SI (m, s, rad).

The loader rejects what no c(t) can fix, naming it (:class:`InfeasibleScenarioError`): a
target beyond the arm's reach (the sum of its link lengths sqrt(a_i^2 + d_i^2) and the tool
offset), a blend longer than half the duration, and a task whose lock-free run with c = 0
already breaks eq. (12), the position threshold of eq. (26) or meets a singular Jacobian
(which joint or axis, when and by how much).
"""

from dataclasses import dataclass
import hashlib
import json
from pathlib import Path

from fault_tolerant_planner.core.arm_model import ArmModel, load_arm_model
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


def _start_configuration(data: dict, n: int, source: str) -> np.ndarray:
    has_deg, has_rad = 'start_configuration_deg' in data, 'start_configuration_rad' in data
    if has_deg == has_rad:
        raise ConfigError('start_configuration_deg',
                          'give exactly one of start_configuration_deg, start_configuration_rad',
                          source=source)
    key = 'start_configuration_deg' if has_deg else 'start_configuration_rad'
    values = as_vector(data[key], key, n, source=source)
    return np.deg2rad(values) if has_deg else values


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
    n = arm.n_joints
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
        start_configuration=_start_configuration(data, n, source), target_position=target,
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
    check = check_run(arm, path, run.qd, run.deviation, scenario.position_threshold)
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
