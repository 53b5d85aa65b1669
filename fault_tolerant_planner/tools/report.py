"""
``ftplanner report``: beyond the paper, side by side with the paper's method.

1. c(t) optimised directly for eq. (30) against the paper's sample-then-fit c_k(t): average and
   max jump over every lock time, reductions, the largest step change of qd in a lock-free run
   (the paper's cut at the segment points adds one), and the position deviation.
2. Every joint: its own c_k(t) by both methods as ``precompute`` makes and checks it (average
   and max reduction, or why precompute writes none), and one c(t) for a lock of an unknown
   joint (mean relative jump over the joints whose c = 0 lock passes the checks), with what
   each joint gives up against its own c_k(t).
3. Detection without a report: what a late switch costs in jump and deviation, per delay.
4. Drift: max end-effector deviation with and without task-space feedback, and the jump kept.
"""

from fault_tolerant_planner.core.coefficient_file import ANY_JOINT
from fault_tolerant_planner.core.delayed_lock import simulate_loop
from fault_tolerant_planner.core.methods import FILE_METHODS, Method
from fault_tolerant_planner.core.online_planner import DEFAULT_GAIN
from fault_tolerant_planner.core.scenario import Scenario
from fault_tolerant_planner.tools.pipeline import direct_lock, precompute, unknown_lock
import numpy as np

DELAYS = (0, 1, 2, 3, 5)               # control intervals
LOCK_TIMES = (2.0, 4.0, 6.0, 8.0, 10.0)  # s, for the delay and feedback figures


def _sweep_figures(before, after) -> dict:
    return {'avg_jump': after.average_jump, 'max_jump': float(after.jump_norm.max()),
            'avg_reduction': 1.0 - after.average_jump / before.average_jump,
            'max_reduction': 1.0 - after.jump_norm.max() / before.jump_norm.max(),
            'healthy_max_step_change': after.healthy_max_step,
            'max_position_deviation_m': after.max_deviation.max(axis=0).tolist()}


def beyond_the_paper(scenario: Scenario) -> dict:
    """All four parts' figures (rad/s, m; reductions as fractions)."""
    path = scenario.path()
    names = scenario.arm.joint_names
    k = scenario.lock_index
    paper = unknown_lock(scenario)
    direct = direct_lock(scenario, [k])
    before = paper.sweep_before
    methods = {
        'lock_joint': scenario.lock_joint,
        'uncompensated': {'avg_jump': before.average_jump,
                          'max_jump': float(before.jump_norm.max()),
                          'healthy_max_step_change': before.healthy_max_step,
                          'max_position_deviation_m':
                              before.max_deviation.max(axis=0).tolist()},
        Method.PAPER.value: _sweep_figures(before, paper.sweep_after),
        Method.DIRECT.value: _sweep_figures(before, direct.sweeps[k]),
    }
    joints = {}
    for j in range(scenario.arm.n_joints):
        row = {}
        for method in FILE_METHODS:
            made = precompute(scenario, joint=names[j], method=method)
            entry = {'status': made.status.value, 'reason': made.reason}
            figures = made.verification.get(names[j])
            if figures is not None:
                entry.update(avg_reduction=figures['reduction'],
                             max_reduction=figures['max_reduction'])
                row['avg_jump_uncompensated'] = figures['avg_jump_before']
            row[method.value] = entry
        joints[names[j]] = row
    shared = precompute(scenario, joint=ANY_JOINT, method=Method.DIRECT)
    for name, row in joints.items():
        row['recoverable'] = name in shared.joints
        if name in shared.joints and 'avg_reduction' in row[Method.DIRECT]:
            row['own_reduction'] = row[Method.DIRECT]['avg_reduction']
            row['unknown_joint_reduction'] = shared.verification[name]['reduction']
            row['gives_up'] = row['own_reduction'] - row['unknown_joint_reduction']
        elif name in shared.joints_left_out:
            row['left_out_reason'] = shared.joints_left_out[name]
    c_direct = direct.function(path.times)
    delays = []
    for d in DELAYS:
        runs = [simulate_loop(scenario.arm, path, scenario.start_configuration, c_direct,
                              locked=(k,), lock_step=int(round(t / path.dt)),
                              delay_steps=d) for t in LOCK_TIMES]
        delays.append({'delay_ticks': d, 'delay_s': d * path.dt,
                       'avg_jump': float(np.mean([np.linalg.norm(r.jump) for r in runs])),
                       'max_position_deviation_m': float(max(r.max_deviation.max()
                                                             for r in runs))})
    drift = {}
    for gain in (0.0, DEFAULT_GAIN):
        free = simulate_loop(scenario.arm, path, scenario.start_configuration, c_direct,
                             gain=gain)
        locked = [simulate_loop(scenario.arm, path, scenario.start_configuration, c_direct,
                                locked=(k,), lock_step=int(round(t / path.dt)), gain=gain)
                  for t in LOCK_TIMES]
        drift[f'K={gain:g}'] = {
            'gain_per_s': gain, 'healthy_max_deviation_m': float(free.max_deviation.max()),
            'locked_max_deviation_m': float(max(r.max_deviation.max() for r in locked)),
            'avg_jump': float(np.mean([np.linalg.norm(r.jump) for r in locked]))}
    return {'methods': methods, 'joints': joints,
            'joints_left_out_of_unknown': list(shared.joints_left_out),
            'unknown_joint': {'status': shared.status.value, 'reason': shared.reason},
            'detection_delay': delays, 'drift': drift, 'lock_times_s': list(LOCK_TIMES)}


def format_report(figures: dict) -> str:
    """Return the aligned text report of :func:`beyond_the_paper`."""
    m = figures['methods']
    lines = [f'1. c(t) for a lock of {m["lock_joint"]} at an unknown time (every control '
             'interval); rad/s, m',
             '                      avg jump   max jump   avg red.  max red.  healthy step'
             '  max deviation x, y, z (mm)']
    for name in ('uncompensated', *FILE_METHODS):
        row = m[name]
        lines.append(
            f'{name:<20} {row["avg_jump"]:10.4e} {row["max_jump"]:10.4e} '
            f'{_pct(row.get("avg_reduction")):>9} {_pct(row.get("max_reduction")):>9} '
            f'{row["healthy_max_step_change"]:12.4e}  '
            + ', '.join(f'{d * 1e3:.2f}' for d in row['max_position_deviation_m']))
    lines += ['', '2. every joint, its own c_k(t) checked by precompute: mean and max jump '
              'reduction, or why there is none', f'{"joint":<9} {"paper avg":>9} '
              f'{"max":>7}  {"direct avg":>10} {"max":>7}  unknown-joint c(t)   gives up']
    reasons = []
    for name, row in figures['joints'].items():
        cells = []
        for method in FILE_METHODS:
            entry = row[method]
            if entry['status'] == 'ok':
                cells.append(f'{_pct(entry["avg_reduction"]):>9} '
                             f'{_pct(entry["max_reduction"]):>7}')
            else:
                reasons.append(f'  {name} {method}: {entry["status"]}: {entry["reason"]}')
                cells.append(f'{entry["status"]:>17}')
        tail = (f'{_pct(row["unknown_joint_reduction"]):>18} {_pct(row["gives_up"]):>10}'
                if 'gives_up' in row else
                ('   (left out)' if not row['recoverable'] else ''))
        lines.append(f'{name:<9} {cells[0]}  {cells[1]:>18}  {tail}')
    unknown = figures['unknown_joint']
    lines.append(f'unknown-joint c(t): {unknown["status"]}'
                 + (f': {unknown["reason"]}' if unknown['reason'] else ''))
    lines += reasons
    lines += ['', '3. a lock nobody reports: the switch comes d control intervals late '
              f'(locks at {figures["lock_times_s"]} s)', 'delay (ticks, s)   avg jump at '
              'switch   max deviation (mm)']
    for row in figures['detection_delay']:
        lines.append(f'{row["delay_ticks"]:>3} ({row["delay_s"]:.2f} s)   '
                     f'{row["avg_jump"]:18.4e}   {row["max_position_deviation_m"] * 1e3:10.2f}')
    lines += ['', '4. drift: max end-effector deviation (mm) with and without task-space '
              'feedback', 'gain (1/s)   lock-free   with a lock   avg jump at the lock']
    for row in figures['drift'].values():
        lines.append(f'{row["gain_per_s"]:>10g}   {row["healthy_max_deviation_m"] * 1e3:9.3f}'
                     f'   {row["locked_max_deviation_m"] * 1e3:11.3f}   '
                     f'{row["avg_jump"]:.4e}')
    return '\n'.join(lines)


def _pct(value: float | None) -> str:
    return '-' if value is None else f'{100 * value:.1f}%'
