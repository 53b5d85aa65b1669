"""
A task sequence for ``ftplanner demo --tasks FILE``: goals, paths and locks at given times.

The file (YAML)::

    scenario: scenario_4_3.yaml     # its task is the first one, started by planner/start
    planner:                        # optional planner parameters for the goals
      lock_candidates: [joint_2, joint_5]
      max_tip_speed: 0.3            # m/s
      max_tip_accel: 0.15           # m/s^2
    tasks:                          # at: s after the first task started (wall clock)
      - {at: 13.0, goal: [9.0, 1.0, 3.0]}               # planner/goal, m, in frame base
      - {at: 27.0, path: [[8.5, 2.0, 4.0], [8.0, 3.0, 4.5]]}   # planner/path
      - {at: 30.0, lock: joint_2}                       # fault/joint_lock
    timeout_s: 180                  # optional: the whole run

The run ends when every task is sent and the planner is done with the last goal (or rejected
it, or stopped).
"""

from dataclasses import dataclass, field
from pathlib import Path

from fault_tolerant_planner.core.config_fields import load_yaml_mapping
from fault_tolerant_planner.core.errors import ConfigError
import numpy as np

KINDS = ('goal', 'path', 'lock')
PLANNER_KEYS = ('lock_candidates', 'max_tip_speed', 'max_tip_accel', 'feedback_gain')


@dataclass(frozen=True)
class TaskEvent:
    """
    One entry: at ``at`` s, a goal point (3,), a path (M, 3) in m, or the name of a joint to lock.

    :ivar at: s after the first task started.  :ivar kind: ``goal``, ``path`` or ``lock``.
    :ivar value: the point(s) as an array, or the joint name.
    """

    at: float
    kind: str
    value: object

    def label(self) -> str:
        """Return the entry in one line."""
        if self.kind == 'lock':
            return f'lock {self.value}'
        points = np.atleast_2d(self.value)
        return f'{self.kind} ' + ' -> '.join(
            '(' + ', '.join(f'{v:.4g}' for v in p) + ')' for p in points) + ' m'


@dataclass(frozen=True)
class TaskFile:
    """
    A parsed task file.

    :ivar scenario: scenario file (a name in config/ or a path).
    :ivar planner: planner parameters {name: value}.
    :ivar events: the entries in time order.
    :ivar timeout_s: the longest run, s.
    """

    scenario: str
    events: tuple[TaskEvent, ...]
    planner: dict = field(default_factory=dict)
    timeout_s: float = 180.0

    @property
    def goals(self) -> list[TaskEvent]:
        """Return the goal and path entries."""
        return [e for e in self.events if e.kind != 'lock']


def load_task_file(path: str | Path) -> TaskFile:
    """
    Read a task file.

    :raises ConfigError: a missing or malformed field, naming it.
    """
    source = str(path)
    data = load_yaml_mapping(path)
    scenario = data.get('scenario', 'scenario_4_3.yaml')
    if not isinstance(scenario, str) or not scenario:
        raise ConfigError('scenario', 'must name a scenario file', source=source)
    planner = data.get('planner') or {}
    if not isinstance(planner, dict) or set(planner) - set(PLANNER_KEYS):
        raise ConfigError('planner', f'must be a mapping of {", ".join(PLANNER_KEYS)}',
                          source=source)
    timeout = data.get('timeout_s', 180.0)
    if not isinstance(timeout, (int, float)) or not timeout > 0:
        raise ConfigError('timeout_s', f'must be a number > 0, got {timeout!r}', source=source)
    entries = data.get('tasks')
    if not isinstance(entries, list) or not entries:
        raise ConfigError('tasks', 'must be a non-empty list of {at, goal | path | lock}',
                          source=source)
    events = [_event(entry, i, source) for i, entry in enumerate(entries)]
    if not any(e.kind != 'lock' for e in events):
        raise ConfigError('tasks', 'holds no goal or path', source=source)
    return TaskFile(scenario, tuple(sorted(events, key=lambda e: e.at)), dict(planner),
                    float(timeout))


def _event(entry: object, i: int, source: str) -> TaskEvent:
    where = f'tasks[{i}]'
    if not isinstance(entry, dict):
        raise ConfigError(where, 'must be a mapping {at, goal | path | lock}', source=source)
    kinds = [k for k in KINDS if k in entry]
    if len(kinds) != 1 or set(entry) - {'at', *KINDS}:
        raise ConfigError(where, 'must hold at and exactly one of goal, path, lock',
                          source=source)
    at = entry.get('at')
    if isinstance(at, bool) or not isinstance(at, (int, float)) or not at >= 0:
        raise ConfigError(f'{where}.at', f'must be a time >= 0 s, got {at!r}', source=source)
    kind, value = kinds[0], entry[kinds[0]]
    if kind == 'lock':
        if not isinstance(value, str) or not value:
            raise ConfigError(f'{where}.lock', 'must be a joint name', source=source)
        return TaskEvent(float(at), kind, value)
    try:
        points = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        points = np.zeros(0)
    valid = (points.shape == (3,) if kind == 'goal' else
             points.ndim == 2 and points.shape[1:] == (3,) and len(points) > 0)
    if not valid or not np.all(np.isfinite(points)):
        what = 'a point [x, y, z]' if kind == 'goal' else 'a list of points [x, y, z]'
        raise ConfigError(f'{where}.{kind}', f'must be {what} in m, got {value!r}',
                          source=source)
    return TaskEvent(float(at), kind, points)
