"""
The figures of ``ftplanner review``: locks, velocity jumps, rates and deviations of a log.

Joints are matched by name. Times are int ns of one clock (header stamps when they are on the
log's clock, else log times) and are reported in s of task time (see :mod:`.task_clock`).
Which topics are read: :mod:`.review_topics`; the lock, switch and measured-jump rules:
:mod:`.review_locks`. The demo summarises its run with the same code
(:mod:`.run_summary`).
"""

from dataclasses import dataclass, field
import math
from pathlib import Path

from fault_tolerant_planner.core.arm_file import load_arm_model
from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.kinematics import forward_kinematics, position_jacobian
from fault_tolerant_planner.paths import config_file
from fault_tolerant_planner.tools.joint_series import JointSeries
from fault_tolerant_planner.tools.log_reader import LoggedMessage, read_raw_log, stamp_ns
from fault_tolerant_planner.tools.review_locks import (
    find_locks, Lock, measured_window, zero_after_switch)
from fault_tolerant_planner.tools.review_tasks import find_tasks
from fault_tolerant_planner.tools.review_topics import (  # noqa: F401 (re-exported)
    JointTopics, read_joint_topics, resolve_topic, ReviewError, ReviewOptions)
from fault_tolerant_planner.tools.task_clock import task_clock, TaskClock
import numpy as np


@dataclass
class Review:
    """
    The figures (plain JSON values, see :func:`review_log`) and the series for the plots.

    ``series`` holds arrays in s from the time origin: ``commands`` and ``states`` (t,
    velocity rad/s), ``deviation_planner`` and ``deviation_fk`` (t, deviation m),
    ``coefficient`` (t, c rad^2/(m^3 s)); absent keys had no data. ``topics`` is what was
    read, for :mod:`.run_summary`.
    """

    figures: dict
    series: dict = field(default_factory=dict)
    topics: JointTopics | None = None


def review_file(path: str | Path, options: ReviewOptions) -> Review:
    """Read the log at ``path`` (folder, demo output folder or .mcap) and review it."""
    path = Path(path)
    if not path.exists():
        raise ReviewError(f'{path}: no such file or folder')
    log = read_raw_log(path)
    if path.is_dir() and log.files and log.files[0].parent != path:
        log.notes.insert(0, f'{path} holds no .mcap file: read the bag folder '
                            f'{log.files[0].parent}')
    return review_log(log, options, name=str(path))


def review_log(log, options: ReviewOptions, *, name: str = '') -> Review:
    """
    Review a read log (RawLog or DecodedLog): every figure as plain values.

    ``lock`` and ``jump`` are those of the first lock; ``locks`` lists every lock with its
    own ``lock`` and ``jump``. Missing figures are None.
    """
    notes = list(log.notes)
    arm = load_arm_model(config_file(options.arm))
    topics = read_joint_topics(log, options, arm, name, notes)
    states, commands, planner = topics.states, topics.commands, topics.planner
    model = arm if states.names == arm.joint_names else None
    if model is None:
        notes.append(f'the joints are not those of the arm {arm.name}: no kinematics, limits')
    clock = task_clock(planner['task_time'], commands, states, notes, topics.stamped)
    dt = (rate_figures(commands.time_ns)['nominal_period_s'] if commands is not None
          else clock.period_s)
    locks = find_locks(planner, commands, states.names, notes)
    if locks and commands is None:
        notes.append('no commands: the jumps are measured from the joint states alone')
    series = _plot_series(commands, states, planner, clock)
    ends = [lock.event_ns for lock in locks[1:]] + [None]
    rows = [{'lock': _lock_figures(lock, commands, clock, end),
             'jump': jump_figures(lock, commands, states, model, dt, planner, clock, end)}
            for lock, end in zip(locks, ends)]
    source = {'path': name, 'files': [str(f) for f in log.files], 'truncated': log.truncated,
              'messages_read': len(log.messages), 'joint_states_topic': states.topic,
              'commands_topic': commands.topic if commands is not None else None,
              'commands_type': topics.commands_type, 'namespace': topics.namespace,
              'time_base': 'header.stamp' if topics.stamped else 'log time',
              'ticks_from': clock.source, 'arm': model.name if model is not None else None,
              'topics': dict(log.topic_types)}
    figures = {
        'source': source, 'joints': list(states.names),
        'period_s': dt if dt is not None else rate_figures(states.time_ns)['nominal_period_s'],
        'commands': rate_figures(commands.time_ns) if commands is not None else None,
        'joint_states': rate_figures(states.time_ns),
        'lock': rows[0]['lock'] if rows else None, 'jump': rows[0]['jump'] if rows else None,
        'locks': rows,
        'tasks': find_tasks(planner['status'], clock.seconds),
        'deviation': _deviations(planner, states, model, clock, series),
        'limits': (limit_figures(model, commands, states, locks, dt)
                   if model is not None else None),
        'notes': notes}
    return Review(figures, series, topics)


def _plot_series(commands: JointSeries | None, states: JointSeries, planner: dict,
                 clock: TaskClock) -> dict:
    """Velocities (rad/s) and c (rad^2/(m^3 s)) over time in s from the clock's origin."""
    series = {}
    for key, arrays in (('commands', commands), ('states', states)):
        if arrays is not None:
            series[key] = ((arrays.time_ns - clock.origin_ns) * 1e-9, arrays.velocity)
    if planner['coefficient']:
        series['coefficient'] = (
            (np.array([m.log_time_ns for m in planner['coefficient']]) - clock.origin_ns)
            * 1e-9, np.array([m.message.data for m in planner['coefficient']]))
    return series


def rate_figures(time_ns: np.ndarray, nominal_period_s: float | None = None) -> dict:
    """
    Count, mean and nominal period, p99 |period - nominal|, missed ticks (s).

    ``time_ns`` holds at least two times; the nominal period is the median one unless given.
    """
    periods = np.diff(time_ns) * 1e-9
    nominal = float(np.median(periods)) if nominal_period_s is None else nominal_period_s
    missed = int(np.maximum(np.round(periods / nominal) - 1, 0).sum()) if nominal > 0 else 0
    return {'count': int(len(time_ns)), 'mean_period_s': float(periods.mean()),
            'nominal_period_s': nominal, 'rate_hz': 1.0 / float(periods.mean()),
            'p99_period_error_s': float(np.percentile(np.abs(periods - nominal), 99)),
            'max_period_s': float(periods.max()), 'missed_ticks': missed}


def _time_ns(logged: LoggedMessage, stamped: bool) -> int:
    return stamp_ns(logged.message) if stamped else logged.log_time_ns


def _in_window(messages: list[LoggedMessage], start_ns: int,
               end_ns: int | None) -> list[LoggedMessage]:
    return [m for m in messages
            if m.log_time_ns >= start_ns and (end_ns is None or m.log_time_ns < end_ns)]


def _lock_figures(lock: Lock, commands: JointSeries | None, clock: TaskClock,
                  end_ns: int | None) -> dict:
    """Locked joints, lock angles (rad), event times (s) and latencies (s, log times)."""
    lock_ns = lock.message.log_time_ns if lock.message is not None else None
    locked_ns = lock.locked.log_time_ns if lock.locked is not None else None
    switch_ns = switch_log_ns = None
    if lock.switch is not None:
        switch_ns = int(commands.time_ns[lock.switch])
        switch_log_ns = int(commands.log_time_ns[lock.switch])

    def latency(end):
        return None if None in (lock_ns, end) else (end - lock_ns) * 1e-9

    return {'joint': lock.joints[0], 'locked_joints': list(lock.joints),
            'lock_message_joint': lock.message.message.data if lock.message else None,
            'lock_message_time_s': clock.seconds(lock_ns),
            'locked_joints_time_s': clock.seconds(locked_ns),
            'lock_angle_rad': lock.lock_angles(),
            'switch_tick': clock.tick(lock.switch),
            'switch_time_s': (clock.command_time_s(lock.switch, commands)
                              if switch_ns is not None else None),
            'locked_zero_after_switch': (zero_after_switch(lock, commands, end_ns)
                                         if lock.switch is not None else None),
            'latency_lock_to_locked_joints_s': latency(locked_ns),
            'latency_lock_to_switch_s': latency(switch_log_ns)}


def jump_figures(lock: Lock, commands: JointSeries | None, states: JointSeries,
                 model: ArmModel | None, dt: float, planner: dict, clock: TaskClock,
                 end_ns: int | None = None) -> dict:
    """
    Velocity jumps at the switch (rad/s), their acceleration demand jump/dt (rad/s^2).

    Commanded: the switch command minus the one before; measured: from the joint states
    (see :func:`review_locks.measured_window`). ``dt`` is the nominal command period; without
    commands (None) the measured window's duration is used instead, and ``dt_source`` says so.
    """
    window = measured_window(lock, states)
    out = {'dt_s': dt, 'dt_source': 'command period'}
    if dt is None and window is not None:
        out.update(dt_s=float(np.diff(states.time_ns[list(window)])[0]) * 1e-9,
                   dt_source='measured window')
    dt = out['dt_s'] or math.nan
    commanded = measured = None
    if commands is not None and lock.switch is not None:
        k = lock.switch
        commanded = commands.velocity[k] - commands.velocity[k - 1]
        out['c_at_switch'] = _nearest_value(planner['coefficient'],
                                            int(commands.log_time_ns[k]))
    if window is not None:
        before, after = window
        measured = states.velocity[after] - states.velocity[before]
        out['measured_window_s'] = [clock.seconds(int(states.time_ns[i])) for i in window]
    for key, jump in (('commanded', commanded), ('measured', measured)):
        out[key] = None if jump is None else {
            'jump_rad_s': _values(jump), 'accel_rad_s2': _values(jump / dt),
            'norm_rad_s': _number(np.linalg.norm(jump)),
            'norm_accel_rad_s2': _number(np.linalg.norm(jump) / dt)}
    out['end_effector'] = (_end_effector_jump(model, states, window, commanded, measured)
                           if model is not None and window is not None else None)
    out['planner'] = _planner_jump(planner, states.names, clock, lock.event_ns, end_ns)
    return out


def _end_effector_jump(model: ArmModel, states: JointSeries, window: tuple[int, int],
                       commanded: np.ndarray | None, measured: np.ndarray) -> dict:
    """
    End-effector velocity jumps J_P(q) times the joint jumps, m/s.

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


def _planner_jump(planner: dict, joints: tuple[str, ...], clock: TaskClock, start_ns: int,
                  end_ns: int | None) -> dict | None:
    """Return the jump the planner reported for this lock: velocity_jump, diagnostics."""
    out = {}
    jumps = _in_window(planner['jump'], start_ns, end_ns)
    if jumps:
        first = jumps[0]
        by_name = dict(zip(first.message.name, first.message.velocity))
        out['jump_rad_s'] = [_number(by_name.get(j, math.nan)) for j in joints]
        out['time_s'] = clock.seconds(_time_ns(first, planner['stamped']))
    values = {}
    for array in _in_window(planner['diagnostics'], start_ns, end_ns):
        for status in array.message.status:
            pairs = {kv.key: kv.value for kv in status.values}
            if status.name == 'planner' and 'jump_norm_rad_s' in pairs:
                values = pairs
    if values:
        out['diagnostics_norm_rad_s'] = _parsed(values.get('jump_norm_rad_s'))
        out['diagnostics_jump_time_s'] = _parsed(values.get('jump_time_s'))
    return out or None


def _parsed(text: str | None) -> float | None:
    """Parse a diagnostics value as a number, None if absent or not a number."""
    try:
        return _number(float(text))
    except (TypeError, ValueError):
        return None


def _nearest_value(messages: list[LoggedMessage], log_time_ns: int) -> float | None:
    if not messages:
        return None
    times = np.array([m.log_time_ns for m in messages])
    return float(messages[int(np.argmin(np.abs(times - log_time_ns)))].message.data)


def _points(messages: list[LoggedMessage], stamped: bool) -> tuple[np.ndarray, np.ndarray]:
    """Return the times (int ns) and positions (K, 3), m, of PointStamped messages."""
    return (np.array([_time_ns(m, stamped) for m in messages], dtype=np.int64),
            np.array([[m.message.point.x, m.message.point.y, m.message.point.z]
                      for m in messages]))


def _deviations(planner: dict, states: JointSeries, model: ArmModel | None,
                clock: TaskClock, series: dict) -> dict:
    """Max |actual - desired| end-effector position per axis, m: planner's points and FK."""
    out = {'planner_max_m': None, 'fk_max_m': None}
    if len(planner['desired']) < 2:
        return out
    stamped = planner['stamped']
    t_desired, p_desired = _points(planner['desired'], stamped)
    candidates = {'planner': None, 'fk': None}
    if planner['actual']:
        candidates['planner'] = _points(planner['actual'], stamped)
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
            series[f'deviation_{key}'] = ((t - clock.origin_ns) * 1e-9, deviation)
    return out


def position_deviation(t_desired: np.ndarray, p_desired: np.ndarray, t_actual: np.ndarray,
                       p_actual: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    Deviation actual - desired at the actual times inside the desired span, (t ns, m).

    The planner stamps the desired point with its tick time and the actual point with the
    time of the joint state it measured, so the desired points (times int ns) are
    interpolated linearly at the actual times; the deviation has shape (K, 3).
    """
    order = np.argsort(t_desired)
    t_desired, p_desired = t_desired[order], p_desired[order]
    inside = (t_actual >= t_desired[0]) & (t_actual <= t_desired[-1])
    relative = (t_desired - t_desired[0]) * 1e-9
    at = (t_actual[inside] - t_desired[0]) * 1e-9
    desired = np.stack([np.interp(at, relative, p_desired[:, k]) for k in range(3)], axis=1)
    return t_actual[inside], p_actual[inside] - desired


def limit_figures(model: ArmModel, commands: JointSeries | None, states: JointSeries,
                  locks: list[Lock], dt: float) -> dict:
    """
    Joint speeds (rad/s) and command accelerations (rad/s^2) against the arm's limits.

    The command steps at the switches are left out of the accelerations: they are the jumps,
    whose demand is compared with the limit on lines of their own.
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
        switches = sorted({lock.switch for lock in locks if lock.switch is not None})
        for switch in switches:
            jump = np.abs(commands.velocity[switch] - commands.velocity[switch - 1])
            checks.append(('acceleration demand of the jump', _values(jump / dt),
                           model.acceleration_limit, 'rad/s^2'))
        steps = np.delete(steps, [s - 1 for s in switches], axis=0)
        out['max_commanded_speed_rad_s'] = _values(np.nanmax(np.abs(commands.velocity),
                                                             axis=0))
        out['max_commanded_accel_rad_s2'] = (_values(np.nanmax(steps, axis=0)) if len(steps)
                                             else None)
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
