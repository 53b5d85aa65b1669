"""``ftplanner reproduce``: the paper's Sections 4.2-4.4, side by side with its values."""

from fault_tolerant_planner.core.scenario import load_scenario
from fault_tolerant_planner.core.trajectory import simulate
from fault_tolerant_planner.paths import config_file
from fault_tolerant_planner.tools.pipeline import known_lock, unknown_lock
import numpy as np

# Table 3 of the paper (rad/s, rad/s^2) and the figures quoted in Sections 4.2-4.4.
PAPER_TABLE_3 = {
    'jump_before': [7.891e-3, 1.940e-2, 3.682e-3, 5.114e-4, 2.774e-4, 6.048e-4, 0.0],
    'accel_before': [1.578e-1, 3.880e-1, 7.364e-2, 1.023e-2, 5.548e-3, 1.210e-2, 0.0],
    'jump_after': [1.476e-3, 2.584e-3, 1.185e-3, 3.323e-4, 6.454e-4, 1.259e-4, 0.0],
    'accel_after': [2.952e-2, 5.168e-2, 2.370e-2, 6.646e-3, 1.291e-2, 2.518e-3, 0.0],
    'reduction_per_joint': [0.8129, 0.8668, 0.6782, 0.3502, -0.5762, 0.7918, None],
    'jump_norm_before': 2.128e-2, 'jump_norm_after': 3.287e-3, 'reduction': 0.8455,
    'max_position_deviation_m': 4e-3,
}
PAPER_SECTION_4_4 = {'avg_jump_before': 0.0172, 'avg_jump_after': 4.9e-3, 'reduction': 0.715,
                     'avg_accel_before': 0.344, 'avg_accel_after': 0.098,
                     'segments': [1.1, 10.9]}


def reproduce(*, scenario_4_2: str = 'scenario_4_2.yaml',
              scenario_4_3: str = 'scenario_4_3.yaml') -> tuple[dict, dict]:
    """Run Sections 4.2-4.4; return the JSON-ready figures and the raw results for plots."""
    s42 = load_scenario(config_file(scenario_4_2))
    result, before, after = known_lock(s42)
    dt = s42.control_interval
    section_4_2 = {
        'lock_joint': s42.lock_joint, 'lock_time_s': s42.lock_time,
        'jump_before': np.abs(before.jump).tolist(),
        'accel_before': (np.abs(before.jump) / dt).tolist(),
        'jump_norm_before': float(np.linalg.norm(before.jump)),
        'c_opt': result.c, 'c_units': 'rad^2/(m^3 s)',
        'feasible_c': list(result.feasible_interval),
        'jump_after': np.abs(after.jump).tolist(),
        'accel_after': (np.abs(after.jump) / dt).tolist(),
        'jump_norm_after': float(np.linalg.norm(after.jump)),
        'reduction': result.reduction,
        'reduction_per_joint': _reduction(before.jump, after.jump),
        'max_position_deviation_m': after.max_deviation.tolist(),
        'max_position_deviation_before_m': before.max_deviation.tolist(),
        'max_position_deviation_lock_free_c0_m': simulate(
            s42.arm, s42.path(), s42.start_configuration, 0.0).max_deviation.tolist(),
    }
    s43 = load_scenario(config_file(scenario_4_3))
    unknown = unknown_lock(s43)
    fit, b, a = unknown.fit, unknown.sweep_before, unknown.sweep_after
    section_4_4 = {
        'lock_joint': s43.lock_joint,
        'avg_jump_before': b.average_jump, 'avg_jump_after': a.average_jump,
        'reduction': 1.0 - a.average_jump / b.average_jump,
        'avg_accel_before': b.average_acceleration, 'avg_accel_after': a.average_acceleration,
        'max_jump_before': float(b.jump_norm.max()), 'max_jump_after': float(a.jump_norm.max()),
        'max_position_deviation_m': a.max_deviation.max(axis=0).tolist(),
        'healthy_max_step_change': a.healthy_max_step,
        'fit': {'coefficients': fit.function.coefficients.tolist(), 'order': fit.order,
                'e': fit.e, 'relative_e': fit.relative_e,
                'meets_threshold': bool(fit.meets_threshold),
                'segments': list(fit.function.segments)},
        'samples': {'times': unknown.samples.times.tolist(), 'c': unknown.samples.c.tolist()},
    }
    figures = {'section_4_2': section_4_2, 'section_4_4': section_4_4,
               'paper': {'table_3': PAPER_TABLE_3, 'section_4_4': PAPER_SECTION_4_4}}
    raw = {'s42': s42, 'result': result, 'before': before, 'after': after, 's43': s43,
           'unknown': unknown}
    return figures, raw


NO_JUMP = 1e-12   # rad/s; below this a joint did not jump (joint 7 of Table 3)


def _reduction(before: np.ndarray, after: np.ndarray) -> list[float | None]:
    """Per-joint 1 - |after| / |before|; None where there was no jump."""
    return [None if b < NO_JUMP else float(1.0 - a / b) for b, a in
            zip(np.abs(before), np.abs(after))]


def format_report(figures: dict) -> str:
    """Return the aligned text report of :func:`reproduce`."""
    s42, s44 = figures['section_4_2'], figures['section_4_4']
    paper = figures['paper']['table_3']
    lines = [
        f'Section 4.2: lock of {s42["lock_joint"]} at {s42["lock_time_s"]} s '
        '(units: rad/s, rad/s^2; c in rad^2/(m^3 s))',
        'Table 3       jump before          accel before         jump after'
        '           reduction',
        'joint         ours       paper     ours       paper     ours       paper'
        '     ours     paper',
    ]
    for j in range(len(s42['jump_before'])):
        red = s42['reduction_per_joint'][j]
        paper_red = paper['reduction_per_joint'][j]
        lines.append(
            f'{j + 1:<5}    {s42["jump_before"][j]:10.3e} {paper["jump_before"][j]:9.3e}'
            f' {s42["accel_before"][j]:10.3e} {paper["accel_before"][j]:9.3e}'
            f' {s42["jump_after"][j]:10.3e} {paper["jump_after"][j]:9.3e}'
            f' {_percent(red):>8} {_percent(paper_red):>8}')
    lines += [
        f'norm     {s42["jump_norm_before"]:10.3e} {paper["jump_norm_before"]:9.3e}'
        f' {s42["jump_norm_before"] / 0.05:10.3e} {4.256e-1:9.3e}'
        f' {s42["jump_norm_after"]:10.3e} {paper["jump_norm_after"]:9.3e}'
        f' {_percent(s42["reduction"]):>8} {_percent(paper["reduction"]):>8}',
        f'feasible c: [{s42["feasible_c"][0]:.3e}, {s42["feasible_c"][1]:.3e}]   optimal c: '
        f'{s42["c_opt"]:.4e}   (paper: [0, 0.36] and 0.25 in other units)',
        'max position deviation (x, y, z): '
        + ', '.join(f'{d * 1e3:.2f}' for d in s42['max_position_deviation_m'])
        + ' mm with c_opt; '
        + ', '.join(f'{d * 1e3:.2f}' for d in s42['max_position_deviation_before_m'])
        + ' mm with c = 0 and the lock; '
        + ', '.join(f'{d * 1e3:.2f}' for d in s42['max_position_deviation_lock_free_c0_m'])
        + ' mm with c = 0 lock-free (paper: < 4 mm)',
        '',
        f'Sections 4.3-4.4: lock of {s44["lock_joint"]} at any step',
        'c_k(t) = ' + ' + '.join(f'{a:.4e} t^{i}' for i, a in
                                 enumerate(s44['fit']['coefficients'])),
        f'fit order {s44["fit"]["order"]}, e = {s44["fit"]["e"]:.3e} (relative '
        f'{s44["fit"]["relative_e"]:.2e}), segment points t_s1 = '
        f'{s44["fit"]["segments"][0]:.2f} s, t_s2 = {s44["fit"]["segments"][1]:.2f} s '
        '(paper: 1.1 s, 10.9 s)',
    ]
    p44 = figures['paper']['section_4_4']
    lines += [
        '                      ours       paper',
        f'avg jump before   {s44["avg_jump_before"]:10.4e} {p44["avg_jump_before"]:10.4e}',
        f'avg jump after    {s44["avg_jump_after"]:10.4e} {p44["avg_jump_after"]:10.4e}',
        f'reduction         {_percent(s44["reduction"]):>10} {_percent(p44["reduction"]):>10}',
        f'avg accel before  {s44["avg_accel_before"]:10.4f} {p44["avg_accel_before"]:10.4f}',
        f'avg accel after   {s44["avg_accel_after"]:10.4f} {p44["avg_accel_after"]:10.4f}',
        f'max jump before / after: {s44["max_jump_before"]:.4e} / {s44["max_jump_after"]:.4e}',
        'max position deviation over all lock times (x, y, z): '
        + ', '.join(f'{d * 1e3:.2f}' for d in s44['max_position_deviation_m']) + ' mm',
        '',
        'The paper is inconsistent in joint 5: its printed reduction (-57.62%) does not follow',
        'from its own jumps (2.774e-4 -> 6.454e-4 rad/s is -132.66%), and its norm row agrees',
        'with our joint-5 jump as well as with its own.',
    ]
    return '\n'.join(lines)


def _percent(value: float | None) -> str:
    return '-' if value is None else f'{100 * value:.2f}%'
