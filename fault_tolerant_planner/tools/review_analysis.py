"""The figures of ``ftplanner review``: lock, velocity jumps, rates and deviations of a log.

Joints are matched by name. Times are int ns of one clock (see :func:`log_reader.use_stamps`)
and are reported in s from the first command (tick 0), or from the first joint state without
commands.
"""

from dataclasses import dataclass, field
import math
from pathlib import Path

import numpy as np

from fault_tolerant_planner.core.arm_model import ArmModel, load_arm_model
from fault_tolerant_planner.core.errors import PlannerError
from fault_tolerant_planner.core.kinematics import forward_kinematics, position_jacobian
from fault_tolerant_planner.paths import config_file
from fault_tolerant_planner.tools.log_reader import (
    differentiate, joint_series, JointSeries, LoggedMessage, RawLog, read_raw_log, stamp_ns,
    use_stamps)

JOINT_STATE = 'sensor_msgs/msg/JointState'
ZERO_VELOCITY_RAD_S = 1e-12   # a locked joint commanded at most this is commanded zero


class ReviewError(PlannerError, ValueError):
    """The log cannot be reviewed as asked (missing or mistyped topic); one-line message."""


@dataclass(frozen=True)
class ReviewOptions:
    """What to read: topics (None: the defaults), namespace of the planner's topics, arm."""

    joint_states: str | None = None
    commands: str | None = None
    namespace: str = ''
    arm: str = 'ssrms_arm.yaml'


@dataclass
class Review:
    """The figures (plain JSON values, see :func:`review_log`) and the series for the plots.

    ``series`` holds arrays in s from the time origin: ``commands`` and ``states`` (t,
    velocity rad/s), ``deviation_planner`` and ``deviation_fk`` (t, deviation m),
    ``coefficient`` (t, c rad^2/(m^3 s)); absent keys had no data.
    """

    figures: dict
    series: dict = field(default_factory=dict)


def resolve_topic(name: str, namespace: str = '') -> str:
    """``/name`` as given, or ``name`` under ``namespace``, as a fully qualified topic name."""
    if name.startswith('/'):
        return name
    return '/' + '/'.join(p for p in (namespace.strip('/'), name) if p)


def review_file(path: str | Path, options: ReviewOptions) -> Review:
    """Read the log at ``path`` (folder or .mcap) and review it."""
    path = Path(path)
    if not path.exists():
        raise ReviewError(f'{path}: no such file or folder')
    return review_log(read_raw_log(path), options, name=str(path))


def review_log(log: RawLog, options: ReviewOptions, *, name: str = '') -> Review:
    """The review of a read log: every figure of the report as plain values (None: n/a)."""
    notes = list(log.notes)
    arm = load_arm_model(config_file(options.arm))
    states, commands, stamped = _joint_topics(log, options, arm, name, notes)
    model = arm if states.names == arm.joint_names else None
    if model is None:
        notes.append(f'the joints are not those of the arm {arm.name}: no kinematics, limits')
    reference = commands if commands is not None else states
    t0 = int(reference.time_ns[0])
    dt = rate_figures(reference.time_ns)['nominal_period_s']
    planner = _planner_topics(log, options.namespace, stamped, notes)
    lock = find_lock(planner, commands, states.names, notes)
    series = _plot_series(commands, states, planner, t0)
    source = {'path': name, 'files': [str(f) for f in log.files], 'truncated': log.truncated,
              'messages_read': len(log.messages), 'joint_states_topic': states.topic,
              'commands_topic': commands.topic if commands is not None else None,
              'time_base': 'header.stamp' if stamped else 'log time',
              'arm': model.name if model is not None else None,
              'topics': dict(log.topic_types)}
    figures = {
        'source': source, 'joints': list(states.names), 'period_s': dt,
        'commands': rate_figures(commands.time_ns) if commands is not None else None,
        'joint_states': rate_figures(states.time_ns),
        'lock': _lock_figures(lock, commands, t0),
        'jump': (jump_figures(lock, commands, states, model, dt, planner, t0)
                 if lock is not None else None),
        'deviation': _deviations(planner, states, model, t0, series),
        'limits': (limit_figures(model, commands, states, lock, dt)
                   if model is not None else None),
        'notes': notes}
    return Review(figures, series)


def _joint_topics(log: RawLog, options: ReviewOptions, arm: ArmModel, name: str,
                  notes: list[str]) -> tuple[JointSeries, JointSeries | None, bool]:
    """Joint states and commands (None if absent) as arrays, and whether stamps are used."""
    states_topic, commands_topic = _pick_topics(log, options)
    state_msgs = log.decode(states_topic)
    if len(state_msgs) < 2:
        cut = ' (the file is truncated)' if log.truncated else ''
        raise ReviewError(f'{name}: fewer than two messages on {states_topic} could be '
                          f'read{cut}')
    command_msgs = log.decode(commands_topic) if commands_topic else []
    stamped = use_stamps(state_msgs + command_msgs)
    joints = _joint_names(state_msgs, arm)
    states = joint_series(state_msgs, states_topic, joints, stamped)
    commands = (joint_series(command_msgs, commands_topic, joints, stamped)
                if len(command_msgs) >= 2 else None)
    if commands_topic and commands is None:
        notes.append(f'fewer than two messages on {commands_topic}: no commanded figures')
    if not np.isfinite(states.velocity).any():
        states = differentiate(states)
        notes.append(f'{states_topic} has no velocities: measured velocities are position '
                     'differences')
    return states, commands, stamped


def _plot_series(commands: JointSeries | None, states: JointSeries, planner: dict,
                 t0: int) -> dict:
    """Velocities (rad/s) and c (rad^2/(m^3 s)) over time in s from ``t0`` (int ns)."""
    series = {}
    for key, arrays in (('commands', commands), ('states', states)):
        if arrays is not None:
            series[key] = ((arrays.time_ns - t0) * 1e-9, arrays.velocity)
    if planner['coefficient']:
        series['coefficient'] = (
            (np.array([m.log_time_ns for m in planner['coefficient']]) - t0) * 1e-9,
            np.array([m.message.data for m in planner['coefficient']]))
    return series


def _pick_topics(log: RawLog, options: ReviewOptions) -> tuple[str, str | None]:
    typed = log.topics_of_type(JOINT_STATE)
    if not typed:
        cut = ' (the file is truncated)' if log.truncated else ''
        raise ReviewError(f'no {JOINT_STATE} topic in the log{cut}')
    topics = []
    for given, default in ((options.joint_states, 'joint_states'),
                           (options.commands, 'joint_commands')):
        topic = resolve_topic(given or default, options.namespace)
        if topic not in log.topic_types:
            if given is None and default == 'joint_commands':
                topics.append(None)
                continue
            raise ReviewError(f'topic {topic} is not in the log; its {JOINT_STATE} topics: '
                              f'{", ".join(typed)}')
        if log.topic_types[topic] != JOINT_STATE:
            raise ReviewError(f'topic {topic} is {log.topic_types[topic]}, not {JOINT_STATE}')
        topics.append(topic)
    return topics[0], topics[1]


def _joint_names(messages: list[LoggedMessage], arm: ArmModel) -> tuple[str, ...]:
    """The arm's joints if every message names them all, else the first message's names."""
    if all(set(arm.joint_names) <= set(m.message.name) for m in messages):
        return arm.joint_names
    return tuple(messages[0].message.name)


def rate_figures(time_ns: np.ndarray) -> dict:
    """Count, mean and nominal (median) period, p99 |period - nominal|, missed ticks (s).

    ``time_ns`` holds at least two times.
    """
    periods = np.diff(time_ns) * 1e-9
    nominal = float(np.median(periods))
    missed = int(np.maximum(np.round(periods / nominal) - 1, 0).sum()) if nominal > 0 else 0
    return {'count': int(len(time_ns)), 'mean_period_s': float(periods.mean()),
            'nominal_period_s': nominal, 'rate_hz': 1.0 / float(periods.mean()),
            'p99_period_error_s': float(np.percentile(np.abs(periods - nominal), 99)),
            'max_period_s': float(periods.max()), 'missed_ticks': missed}


def _planner_topics(log: RawLog, namespace: str, stamped: bool, notes: list[str]) -> dict:
    """The fault and planner topics that are present with their expected types."""
    expected = {'lock': ('fault/joint_lock', 'std_msgs/msg/String'),
                'locked': ('planner/locked_joints', JOINT_STATE),
                'jump': ('planner/velocity_jump', JOINT_STATE),
                'desired': ('planner/desired_position', 'geometry_msgs/msg/PointStamped'),
                'actual': ('planner/actual_position', 'geometry_msgs/msg/PointStamped'),
                'coefficient': ('planner/coefficient', 'std_msgs/msg/Float64'),
                'diagnostics': ('diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')}
    found = {'stamped': stamped}
    for key, (name, type_name) in expected.items():
        topic = resolve_topic(name, namespace)
        found[key] = []
        if topic in log.topic_types and log.topic_types[topic] != type_name:
            notes.append(f'{topic} is {log.topic_types[topic]}, not {type_name}: not used')
        elif topic in log.topic_types:
            found[key] = log.decode(topic)
    return found


def _time_ns(logged: LoggedMessage, stamped: bool) -> int:
    return stamp_ns(logged.message) if stamped else logged.log_time_ns


@dataclass(frozen=True)
class Lock:
    """The lock found in a log (log times and stamps in int ns, indices into the series)."""

    joints: tuple[str, ...]
    columns: tuple[int, ...]
    message: LoggedMessage | None
    locked: LoggedMessage | None
    switch: int | None
    event_ns: int


def find_lock(planner: dict, commands: JointSeries | None, joints: tuple[str, ...],
              notes: list[str]) -> Lock | None:
    """The lock message, the planner's locked set and the switch command (None: no lock).

    The switch is the first command logged after the lock message (or the locked set) in
    which every locked joint is commanded zero.
    """
    message = planner['lock'][0] if planner['lock'] else None
    locked = next((m for m in planner['locked'] if len(m.message.name)), None)
    if message is None and locked is None:
        return None
    names = (tuple(locked.message.name) if locked is not None
             else (message.message.data.strip(),))
    columns = tuple(joints.index(n) for n in names if n in joints)
    if len(columns) != len(names):
        notes.append(f'locked joints {list(names)} are not all in the joint states')
    event_ns = min(m.log_time_ns for m in (message, locked) if m is not None)
    switch = None
    if commands is not None and columns:
        zero = np.all(np.abs(commands.velocity[:, list(columns)]) <= ZERO_VELOCITY_RAD_S, axis=1)
        after = np.flatnonzero((commands.log_time_ns > event_ns) & zero)
        after = after[after >= 1]
        switch = int(after[0]) if len(after) else None
        if switch is None:
            notes.append('no command after the lock holds the locked joints at zero')
    return Lock(names, columns, message, locked, switch, event_ns)


def _seconds(ns: int | None, t0: int) -> float | None:
    """Time ``ns`` in s after ``t0`` (both int ns), None if unknown."""
    return None if ns is None else (ns - t0) * 1e-9


def _lock_figures(lock: Lock | None, commands: JointSeries | None, t0: int) -> dict | None:
    """Locked joints, lock angles (rad), event times (s) and latencies (s, log times)."""
    if lock is None:
        return None
    lock_ns = lock.message.log_time_ns if lock.message is not None else None
    locked_ns = lock.locked.log_time_ns if lock.locked is not None else None
    switch_ns = switch_log_ns = None
    if lock.switch is not None:
        switch_ns = int(commands.time_ns[lock.switch])
        switch_log_ns = int(commands.log_time_ns[lock.switch])
    angles = (dict(zip(lock.locked.message.name, map(float, lock.locked.message.position)))
              if lock.locked is not None else {})

    def latency(end_ns):
        return None if None in (lock_ns, end_ns) else (end_ns - lock_ns) * 1e-9

    return {'joint': lock.joints[0], 'locked_joints': list(lock.joints),
            'lock_message_joint': lock.message.message.data if lock.message else None,
            'lock_message_time_s': _seconds(lock_ns, t0),
            'locked_joints_time_s': _seconds(locked_ns, t0),
            'lock_angle_rad': {n: angles.get(n) for n in lock.joints},
            'switch_tick': lock.switch, 'switch_time_s': _seconds(switch_ns, t0),
            'latency_lock_to_locked_joints_s': latency(locked_ns),
            'latency_lock_to_switch_s': latency(switch_log_ns)}


def _state_window(lock: Lock, commands: JointSeries | None, states: JointSeries,
                  dt: float) -> tuple[int, int] | None:
    """Joint states before the lock and at the end of the switch command's period."""
    if commands is not None and lock.switch is not None:
        switch_ns = int(commands.time_ns[lock.switch])
        end_ns = (int(commands.time_ns[lock.switch + 1]) if lock.switch + 1 < len(
            commands.time_ns) else switch_ns + int(dt * 1e9))
        first_ns = min(switch_ns, lock.message.log_time_ns) if lock.message else switch_ns
    else:
        first_ns = lock.event_ns
        end_ns = first_ns + int(dt * 1e9)
    before = np.flatnonzero(states.time_ns <= first_ns)
    after = np.flatnonzero(states.time_ns < end_ns)
    if not len(before) or not len(after) or after[-1] <= before[-1]:
        return None
    return int(before[-1]), int(after[-1])


def jump_figures(lock: Lock, commands: JointSeries | None, states: JointSeries,
                 model: ArmModel | None, dt: float, planner: dict, t0: int) -> dict:
    """Velocity jumps at the switch (rad/s), their acceleration demand jump/dt (rad/s^2)."""
    out = {'dt_s': dt}
    commanded = measured = None
    window = _state_window(lock, commands, states, dt)
    if commands is not None and lock.switch is not None:
        k = lock.switch
        commanded = commands.velocity[k] - commands.velocity[k - 1]
        out['c_at_switch'] = _nearest_value(planner['coefficient'],
                                            int(commands.log_time_ns[k]))
    if window is not None:
        before, after = window
        measured = states.velocity[after] - states.velocity[before]
        out['measured_window_s'] = [_seconds(int(states.time_ns[i]), t0) for i in window]
    for key, jump in (('commanded', commanded), ('measured', measured)):
        out[key] = None if jump is None else {
            'jump_rad_s': _values(jump), 'accel_rad_s2': _values(jump / dt),
            'norm_rad_s': _number(np.linalg.norm(jump)),
            'norm_accel_rad_s2': _number(np.linalg.norm(jump) / dt)}
    out['end_effector'] = (_end_effector_jump(model, states, window, commanded, measured)
                           if model is not None and window is not None else None)
    out['planner'] = _planner_jump(planner, states.names, t0)
    return out


def _end_effector_jump(model: ArmModel, states: JointSeries, window: tuple[int, int],
                       commanded: np.ndarray | None, measured: np.ndarray) -> dict:
    """End-effector velocity jumps J_P(q) times the joint jumps, m/s.

    J_P is taken at the last joint state before the lock for both jumps, so that the motion
    planned over the window does not count as jump.
    """
    jacobian = position_jacobian(model, states.position[window[0]])
    out = {}
    for key, jump in (('commanded', commanded), ('measured', measured)):
        ee = None if jump is None else jacobian @ jump
        out[f'{key}_m_s'] = None if ee is None else _values(ee)
        out[f'{key}_norm_m_s'] = None if ee is None else _number(np.linalg.norm(ee))
    return out


def _planner_jump(planner: dict, joints: tuple[str, ...], t0: int) -> dict | None:
    """The jump the planner reported: planner/velocity_jump and its diagnostics."""
    out = {}
    if planner['jump']:
        first = planner['jump'][0]
        by_name = dict(zip(first.message.name, first.message.velocity))
        out['jump_rad_s'] = [_number(by_name.get(j, math.nan)) for j in joints]
        out['time_s'] = _seconds(_time_ns(first, planner['stamped']), t0)
    values = {}
    for array in planner['diagnostics']:
        for status in array.message.status:
            pairs = {kv.key: kv.value for kv in status.values}
            if status.name == 'planner' and 'jump_norm_rad_s' in pairs:
                values = pairs
    if values:
        out['diagnostics_norm_rad_s'] = _parsed(values.get('jump_norm_rad_s'))
        out['diagnostics_jump_time_s'] = _parsed(values.get('jump_time_s'))
    return out or None


def _parsed(text: str | None) -> float | None:
    """A diagnostics value as a number, None if absent or not a number."""
    try:
        return _number(float(text))
    except (TypeError, ValueError):
        return None


def _nearest_value(messages: list[LoggedMessage], log_time_ns: int) -> float | None:
    if not messages:
        return None
    times = np.array([m.log_time_ns for m in messages])
    return float(messages[int(np.argmin(np.abs(times - log_time_ns)))].message.data)


def _deviations(planner: dict, states: JointSeries, model: ArmModel | None, t0: int,
                series: dict) -> dict:
    """Max |actual - desired| end-effector position per axis, m: planner's points and FK."""
    out = {'planner_max_m': None, 'fk_max_m': None}
    if len(planner['desired']) < 2:
        return out
    stamps = planner['stamped']
    t_desired = np.array([_time_ns(m, stamps) for m in planner['desired']])
    p_desired = np.array([[m.message.point.x, m.message.point.y, m.message.point.z]
                          for m in planner['desired']])
    candidates = {'planner': None, 'fk': None}
    if planner['actual']:
        candidates['planner'] = (
            np.array([_time_ns(m, stamps) for m in planner['actual']]),
            np.array([[m.message.point.x, m.message.point.y, m.message.point.z]
                      for m in planner['actual']]))
    if model is not None:
        finite = np.all(np.isfinite(states.position), axis=1)
        candidates['fk'] = (states.time_ns[finite],
                            forward_kinematics(model, states.position[finite]))
    for key, actual in candidates.items():
        if actual is None:
            continue
        t, deviation = position_deviation(t_desired, p_desired, *actual)
        if len(t):
            out[f'{key}_max_m'] = _values(np.abs(deviation).max(axis=0))
            series[f'deviation_{key}'] = ((t - t0) * 1e-9, deviation)
    return out


def position_deviation(t_desired: np.ndarray, p_desired: np.ndarray, t_actual: np.ndarray,
                       p_actual: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Deviation actual - desired at the actual times inside the desired span, (t ns, m).

    The desired points are interpolated linearly; the deviation has shape (K, 3).
    """
    order = np.argsort(t_desired)
    t_desired, p_desired = t_desired[order], p_desired[order]
    inside = (t_actual >= t_desired[0]) & (t_actual <= t_desired[-1])
    relative = (t_desired - t_desired[0]) * 1e-9
    at = (t_actual[inside] - t_desired[0]) * 1e-9
    desired = np.stack([np.interp(at, relative, p_desired[:, k]) for k in range(3)], axis=1)
    return t_actual[inside], p_actual[inside] - desired


def limit_figures(model: ArmModel, commands: JointSeries | None, states: JointSeries,
                  lock: Lock | None, dt: float) -> dict:
    """Joint speeds (rad/s) and command accelerations (rad/s^2) against the arm's limits.

    The command step at the switch is left out of the accelerations: it is the jump, whose
    demand is compared with the limit on its own line.
    """
    out = {'velocity_limit_rad_s': _values(model.velocity_limit),
           'acceleration_limit_rad_s2': _values(model.acceleration_limit),
           'max_measured_speed_rad_s': _values(np.nanmax(np.abs(states.velocity), axis=0)),
           'max_commanded_speed_rad_s': None, 'max_commanded_accel_rad_s2': None,
           'exceeded': []}
    checks = [('measured speed', out['max_measured_speed_rad_s'], model.velocity_limit,
               'rad/s')]
    if commands is not None:
        steps = np.abs(np.diff(commands.velocity, axis=0)) / dt
        if lock is not None and lock.switch is not None:
            steps = np.delete(steps, lock.switch - 1, axis=0)
            jump = np.abs(commands.velocity[lock.switch] - commands.velocity[lock.switch - 1])
            checks.append(('acceleration demand of the jump', _values(jump / dt),
                           model.acceleration_limit, 'rad/s^2'))
        out['max_commanded_speed_rad_s'] = _values(np.abs(commands.velocity).max(axis=0))
        out['max_commanded_accel_rad_s2'] = _values(steps.max(axis=0)) if len(steps) else None
        checks += [('commanded speed', out['max_commanded_speed_rad_s'], model.velocity_limit,
                    'rad/s'),
                   ('commanded acceleration', out['max_commanded_accel_rad_s2'],
                    model.acceleration_limit, 'rad/s^2')]
    for what, values, limits, unit in checks:
        for joint, value, limit in zip(model.joint_names, values or [], limits):
            if value is not None and value > limit:
                out['exceeded'].append(f'{joint}: {what} {value:.4g} {unit} > limit '
                                       f'{limit:.4g} {unit}')
    return out


def _number(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def _values(array: np.ndarray) -> list[float | None]:
    return [_number(v) for v in np.asarray(array, dtype=float)]
