"""``ftplanner report``: beyond the paper, side by side with the paper's method.

1. c(t) optimised directly for eq. (30) against the paper's sample-then-fit c_k(t): average and
   max jump over every lock time, reductions, the largest step change of qd in a lock-free run
   (the paper's cut at the segment points adds one), and the position deviation.
2. Every joint: the joint-specific direct c_k(t), and one c(t) for a lock of an unknown joint
   (mean relative jump over the joints whose lock the task survives), with what each joint
   gives up against its own c_k(t).
3. Detection without a report: what a late switch costs in jump and deviation, per delay.
4. Drift: max end-effector deviation with and without task-space feedback, and the jump kept.
"""

import numpy as np

from fault_tolerant_planner.core.delayed_lock import simulate_loop
from fault_tolerant_planner.core.feedback import DEFAULT_GAIN
from fault_tolerant_planner.core.scenario import Scenario
from fault_tolerant_planner.tools.pipeline import (
    direct_lock, recoverable_joints, unknown_lock)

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
        'paper': _sweep_figures(before, paper.sweep_after),
        'direct': _sweep_figures(before, direct.sweeps[k]),
    }
    good, bad = recoverable_joints(scenario)
    unknown = direct_lock(scenario, good)
    joints = {}
    for j in range(scenario.arm.n_joints):
        own = direct if j == k else direct_lock(scenario, [j])
        zero = own.uncompensated[j].average_jump
        row = {'avg_jump_uncompensated': zero,
               'own_reduction': 1.0 - own.sweeps[j].average_jump / zero,
               'recoverable': j in good}
        if j in good:
            row['unknown_joint_reduction'] = 1.0 - unknown.sweeps[j].average_jump / zero
            row['gives_up'] = row['own_reduction'] - row['unknown_joint_reduction']
        joints[names[j]] = row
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
            'joints_left_out_of_unknown': [names[j] for j in bad],
            'detection_delay': delays, 'drift': drift, 'lock_times_s': list(LOCK_TIMES)}


def format_report(figures: dict) -> str:
    """The aligned text report of :func:`beyond_the_paper`."""
    m = figures['methods']
    lines = [f'1. c(t) for a lock of {m["lock_joint"]} at an unknown time (every control '
             'interval); rad/s, m',
             '                      avg jump   max jump   avg red.  max red.  healthy step'
             '  max deviation x, y, z (mm)']
    for name in ('uncompensated', 'paper', 'direct'):
        row = m[name]
        lines.append(
            f'{name:<20} {row["avg_jump"]:10.4e} {row["max_jump"]:10.4e} '
            f'{_pct(row.get("avg_reduction")):>9} {_pct(row.get("max_reduction")):>9} '
            f'{row["healthy_max_step_change"]:12.4e}  '
            + ', '.join(f'{d * 1e3:.2f}' for d in row['max_position_deviation_m']))
    lines += ['', '2. every joint: mean-jump reduction of its own direct c_k(t), and of one '
              'c(t) for an unknown joint', 'joint     uncompensated   own c_k(t)   '
              'unknown-joint c(t)   gives up']
    for name, row in figures['joints'].items():
        if row['recoverable']:
            tail = (f'{_pct(row["unknown_joint_reduction"]):>18} '
                    f'{_pct(row["gives_up"]):>10}')
        else:
            tail = '   (left out: c = 0 already exceeds the position threshold)'
        lines.append(f'{name:<9} {row["avg_jump_uncompensated"]:13.4e} '
                     f'{_pct(row["own_reduction"]):>12} {tail}')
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
