"""Text of ``ftplanner review``: aligned tables of one run, or of a run against a baseline."""

import math

# A per-joint reduction needs a baseline jump above this, rad/s (else it is shown as n/a).
MIN_BASELINE_JUMP_RAD_S = 1e-12


def format_table(header: list[str], rows: list[list[str]], indent: str = '  ',
                 left: int = 1) -> str:
    """Columns padded to their widest cell; the first ``left`` left-aligned, the others right."""
    widths = [max(len(r[i]) for r in [header] + rows) for i in range(len(header))]

    def line(cells):
        padded = [c.ljust(w) if i < left else c.rjust(w)
                  for i, (c, w) in enumerate(zip(cells, widths))]
        return (indent + '  '.join(padded)).rstrip()

    return '\n'.join([line(header), line(['-' * w for w in widths])] + [line(r) for r in rows])


def number(value: float | None, fmt: str = '.4e') -> str:
    """Format a number with ``fmt``, or ``n/a``."""
    return 'n/a' if value is None else format(value, fmt)


def _ms(value: float | None) -> str:
    return 'n/a' if value is None else f'{value * 1e3:.1f} ms'


def _get(tree: dict | None, *keys: str):
    """tree[k1][k2]... or None where a level is missing."""
    for key in keys:
        if not isinstance(tree, dict):
            return None
        tree = tree.get(key)
    return tree


def format_review(figures: dict) -> str:
    """
    Format the report of one run (see :func:`review_analysis.review_log` for the figures).

    With several locks, a table with one row per lock comes first, then each lock's events
    and jumps.
    """
    locks = figures.get('locks') or [{'lock': figures.get('lock'), 'jump': figures.get('jump')}]
    parts = [_source_lines(figures), _task_lines(figures.get('tasks') or [])]
    if len(locks) > 1:
        parts.append(_locks_table(locks))
    for number_, row in enumerate(locks, 1):
        title = f'Lock {number_} of {len(locks)}' if len(locks) > 1 else 'Lock'
        parts += [_lock_lines(row['lock'], title), _jump_lines(figures['joints'], row['jump'])]
    parts += [_deviation_lines([('', figures)]), _rate_lines([('', figures)]),
              _limit_lines(figures.get('limits')), _note_lines(figures['notes'])]
    return '\n\n'.join(p for p in parts if p)


def _task_lines(tasks: list[dict]) -> str:
    """One row per task (``planner/status``): goal, c(t) method, reduction, outcome."""
    if not tasks:
        return ''
    rows = [[str(k), task['task'] or '-', task['goal'] or '-', f'{task["started_s"]:.2f}',
             '-' if task['ended_s'] is None else f'{task["ended_s"]:.2f}',
             task['method'] or '-',
             '-' if task['expected_reduction'] is None
             else f'{100 * task["expected_reduction"]:.1f} %',
             _ms(task['planning_time_s']), _ms(task['latency_s']),
             task['outcome'] or 'running', task['reason'] or '']
            for k, task in enumerate(tasks, 1)]
    header = ['#', 'task', 'goal', 'start [s]', 'end [s]', 'c(t)', 'expected', 'planned',
              'latency', 'outcome', 'reason']
    return f'Tasks ({len(tasks)} in the log)\n' + format_table(header, rows, left=3)


def _locks_table(locks: list[dict]) -> str:
    """One row per lock: joints, event times, switch and the norms of its jumps."""
    rows = []
    for k, row in enumerate(locks, 1):
        lock, jump = row['lock'], row['jump'] or {}
        rows.append([str(k), ','.join(lock['locked_joints']),
                     number(lock['lock_message_time_s'], '.3f'),
                     number(lock['locked_joints_time_s'], '.3f'),
                     'n/a' if lock['switch_tick'] is None else str(lock['switch_tick']),
                     number(lock['switch_time_s'], '.3f'),
                     number(_get(jump, 'commanded', 'norm_rad_s')),
                     number(_get(jump, 'measured', 'norm_rad_s'))])
    header = ['#', 'joints', 'message t [s]', 'locked set t [s]', 'switch tick',
              'switch t [s]', 'commanded |jump| [rad/s]', 'measured |jump| [rad/s]']
    return f'Locks ({len(locks)} in the log)\n' + format_table(header, rows, left=2)


def _source_lines(figures: dict, label: str = '') -> str:
    source = figures['source']
    state = ('TRUNCATED (no footer): the figures are from what could be read'
             if source['truncated'] else 'complete')
    return '\n'.join([
        f'{label}log: {source["path"]} ({source["messages_read"]} messages on '
        f'{len(source["topics"])} topics; {state})',
        f'  joint states {source["joint_states_topic"]}, commands '
        f'{source["commands_topic"] or "none"}, times from {source["time_base"]}, '
        f'arm model {source["arm"] or "none (joint names differ)"}',
        _clock_line(source.get('ticks_from'))])


def _clock_line(ticks_from: str | None) -> str:
    if ticks_from == 'first recorded joint state':
        return '  times from the first recorded joint state (no commands, no ticks)'
    return f'  ticks and task time from the {ticks_from or "first recorded command"}'


def _lock_lines(lock: dict | None, title: str = 'Lock') -> str:
    if lock is None:
        return 'Lock: none in the log (no fault/joint_lock or planner/locked_joints message)'
    angles = ', '.join(f'{j} at {number(a, ".6f")} rad' for j, a in lock['lock_angle_rad'].items())
    locked = ('no planner/locked_joints message' if lock['locked_joints_time_s'] is None
              else angles)
    rows = [
        ['lock message', lock['lock_message_joint'] or 'no fault/joint_lock message',
         number(lock['lock_message_time_s'], '.3f')],
        ['planner locked set', locked, number(lock['locked_joints_time_s'], '.3f')],
        ['planner switch', 'n/a' if lock['switch_tick'] is None
         else f'command tick {lock["switch_tick"]}', number(lock['switch_time_s'], '.3f')]]
    latency = (f'  latency: lock message -> locked set '
               f'{_ms(lock["latency_lock_to_locked_joints_s"])}, -> switch '
               f'{_ms(lock["latency_lock_to_switch_s"])} (log times)')
    if any(value is not None and value < 0 for value in (
            lock['latency_lock_to_locked_joints_s'], lock['latency_lock_to_switch_s'])):
        latency += ('\n  (negative: the recorder received the lock message after the planner '
                    'reacted to it; log times are receive times, each topic on its own)')
    return (title + '\n' + format_table(['event', 'what', 't [s]'], rows, left=2) + '\n'
            + latency)


def _jump_lines(joints: list[str], jump: dict | None) -> str:
    if jump is None:
        return ''
    planner = jump.get('planner') or {}
    rows = []
    for i, joint in enumerate(joints):
        rows.append([joint] + [number(_get(jump, key, field)[i])
                               if _get(jump, key, field) else 'n/a'
                               for key in ('commanded', 'measured')
                               for field in ('jump_rad_s', 'accel_rad_s2')]
                    + [number(planner['jump_rad_s'][i]) if 'jump_rad_s' in planner else 'n/a'])
    planner_norm = planner.get('diagnostics_norm_rad_s')
    rows.append(['norm (eq. 14)'] + [number(_get(jump, key, field))
                                     for key in ('commanded', 'measured')
                                     for field in ('norm_rad_s', 'norm_accel_rad_s2')]
                + [number(planner_norm)])
    header = ['joint', 'commanded [rad/s]', 'accel [rad/s^2]', 'measured [rad/s]',
              'accel [rad/s^2]', 'planner [rad/s]']
    ee = jump.get('end_effector') or {}
    period = ('the nominal command period' if jump.get('dt_source') != 'measured window'
              else 'the measured window: no commands')
    dt = 'n/a' if jump['dt_s'] is None else f'{jump["dt_s"] * 1e3:.2f} ms'
    lines = [f'Velocity jump at the switch (accel = jump / dt, dt = {dt}, {period})',
             format_table(header, rows)]
    for key in ('commanded', 'measured'):
        if ee.get(f'{key}_m_s') is not None:
            vector = ', '.join(number(v) for v in ee[f'{key}_m_s'])
            lines.append(f'  end-effector jump, {key}: ({vector}) m/s, norm '
                         f'{number(ee[f"{key}_norm_m_s"])} m/s')
    window = jump.get('measured_window_s')
    if window:
        lines.append(f'  measured: joint states at t = {window[0]:.3f} s and {window[1]:.3f} s')
    if jump.get('c_at_switch') is not None:
        lines.append(f'  c at the switch: {number(jump["c_at_switch"])} rad^2/(m^3 s)')
    return '\n'.join(lines)


def _deviation_lines(runs: list[tuple[str, dict]]) -> str:
    rows = []
    for label, figures in runs:
        for key, what in (('planner_max_m', 'planner topics'), ('fk_max_m', 'FK of joint_states')):
            values = figures['deviation'][key]
            rows.append([f'{label}{what}'] + ([number(v) for v in values] if values
                                              else ['n/a'] * 3))
    return ('End-effector position deviation, max |actual - desired| per axis\n'
            + format_table(['source', 'x [m]', 'y [m]', 'z [m]'], rows))


def _rate_lines(runs: list[tuple[str, dict]]) -> str:
    rows = []
    for label, figures in runs:
        for key in ('commands', 'joint_states'):
            rate = figures.get(key)
            if rate is None or 'mean_period_s' not in rate:
                continue
            topic = figures['source'][f'{key}_topic']
            rows.append([f'{label}{topic}', str(rate['count']), f'{rate["rate_hz"]:.2f}',
                         f'{rate["mean_period_s"] * 1e3:.3f}',
                         f'{rate["nominal_period_s"] * 1e3:.3f}',
                         f'{rate["p99_period_error_s"] * 1e3:.3f}',
                         f'{rate["max_period_s"] * 1e3:.3f}', str(rate['missed_ticks'])])
    header = ['topic', 'messages', 'rate [Hz]', 'mean period [ms]', 'median [ms]',
              'p99 |period - median| [ms]', 'max [ms]', 'missed ticks']
    title = 'Rates (missed ticks: a period of k medians counts k - 1)'
    return title + '\n' + format_table(header, rows)


def _limit_lines(limits: dict | None, label: str = '') -> str:
    if limits is None:
        return f'{label}Limits: not checked (no arm model for these joints)'
    speed, accel = limits['velocity_limit_rad_s'], limits['acceleration_limit_rad_s2']
    head = (f'{label}Limits (speed {number(max(speed), ".4g")} rad/s, acceleration '
            f'{number(max(accel), ".4g")} rad/s^2): ')
    if not limits['exceeded']:
        return head + 'none exceeded'
    return head + f'{len(limits["exceeded"])} exceeded\n' + '\n'.join(
        f'  {line}' for line in limits['exceeded'])


def _note_lines(notes: list[str]) -> str:
    return '\n'.join(['Notes'] + [f'  {n}' for n in notes]) if notes else ''


def _reduction(this: float | None, baseline: float | None) -> float | None:
    if this is None or baseline is None or abs(baseline) <= MIN_BASELINE_JUMP_RAD_S:
        return None
    return 1.0 - abs(this) / abs(baseline)


def comparison_figures(this: dict, baseline: dict) -> dict:
    """Compare a run with a baseline: per joint |jumps|, 1 - |this| / |baseline| (Table 3)."""
    joints = [j for j in this['joints'] if j in baseline['joints']]
    out = {'joints': joints}
    for key in ('commanded', 'measured'):
        rows = []
        for joint in joints:
            values = [_get(f, 'jump', key, 'jump_rad_s') for f in (this, baseline)]
            pair = [None if v is None else v[f['joints'].index(joint)]
                    for v, f in zip(values, (this, baseline))]
            rows.append({'joint': joint, 'this_rad_s': _abs(pair[0]),
                         'baseline_rad_s': _abs(pair[1]),
                         'reduction': _reduction(pair[0], pair[1])})
        norms = [_get(f, 'jump', key, 'norm_rad_s') for f in (this, baseline)]
        out[key] = {'joints': rows, 'this_norm_rad_s': norms[0], 'baseline_norm_rad_s': norms[1],
                    'norm_reduction': _reduction(*norms)}
    return out


def _abs(value: float | None) -> float | None:
    return None if value is None else abs(value)


def format_comparison(this: dict, baseline: dict) -> str:
    """Both runs side by side: Table 3's shape per joint, then deviations, rates, limits."""
    reduction = comparison_figures(this, baseline)
    runs = (('this', this), ('baseline', baseline))
    dt = {name: _get(f, 'jump', 'dt_s') or f['period_s'] for name, f in runs}
    parts = [_source_lines(this, 'this run: ') + '\n' + _source_lines(baseline, 'baseline: ')]
    parts.append('\n'.join(f'{label}: {_lock_summary(f.get("lock"))}'
                           for label, f in (('this run', this), ('baseline', baseline))))
    for key in ('commanded', 'measured'):
        block = reduction[key]
        rows = [[r['joint'], number(r['baseline_rad_s']), _accel(r['baseline_rad_s'],
                                                                 dt['baseline']),
                 number(r['this_rad_s']), _accel(r['this_rad_s'], dt['this']),
                 _percent(r['reduction'])] for r in block['joints']]
        rows.append(['objective (norm)', number(block['baseline_norm_rad_s']),
                     _accel(block['baseline_norm_rad_s'], dt['baseline']),
                     number(block['this_norm_rad_s']),
                     _accel(block['this_norm_rad_s'], dt['this']),
                     _percent(block['norm_reduction'])])
        header = ['joint', 'baseline |jump| [rad/s]', 'accel [rad/s^2]', 'this |jump| [rad/s]',
                  'accel [rad/s^2]', 'reduction']
        parts.append(f'{key.capitalize()} velocity jump at the switch, reduction = 1 - '
                     '|this| / |baseline|\n' + format_table(header, rows))
    runs = [('this: ', this), ('baseline: ', baseline)]
    parts += [_deviation_lines(runs), _rate_lines(runs),
              _limit_lines(this.get('limits'), 'this run: ') + '\n'
              + _limit_lines(baseline.get('limits'), 'baseline: ')]
    notes = [f'this run: {n}' for n in this['notes']] + [f'baseline: {n}'
                                                         for n in baseline['notes']]
    parts.append(_note_lines(notes))
    return '\n\n'.join(p for p in parts if p)


def _lock_summary(lock: dict | None) -> str:
    if lock is None:
        return 'no lock'
    return (f'{lock["joint"]} locked, switch at t = {number(lock["switch_time_s"], ".3f")} s, '
            f'{_ms(lock["latency_lock_to_switch_s"])} after the lock message')


def _accel(jump: float | None, dt: float | None) -> str:
    return 'n/a' if jump is None or not dt else number(jump / dt)


def _percent(value: float | None) -> str:
    return 'n/a' if value is None or not math.isfinite(value) else f'{value:.2%}'
