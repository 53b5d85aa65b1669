"""
``ftplanner methods``: every compensation method on a scenario's path, side by side.

For an unexpected lock of any candidate joint at every step 1..N, each method is evaluated on
the scenario's path and checked as precompute checks a c(t) (:mod:`core.policy_search`):

- ``c0``: no compensation (the min-norm command J^+ xd, then the reduced one);
- ``paper``: the paper's sampled-and-fitted c_k(t) (one candidate);
- ``direct``: c(t) optimised for the mean relative jump over the candidates (eq. 30);
- ``exclude``: the reduced arm's solution from the start (one candidate: its lock then
  changes no command);
- ``null space (mean | worst | balanced)``: the best verified policy over the whole null
  space for that objective (:mod:`core.null_space`), or c = 0 and why.

Each row: mean and worst jump (eq. 14) over candidates (weighted) and lock steps, their
reductions against c0, the same for the jump the lock adds to the lock-free command, feasible
(every check passes, or breaks only what c0 breaks and no more) or the reason, the lowest
manipulability of the lock-free run and the planning time.
"""

from dataclasses import replace
import time

from fault_tolerant_planner.core.null_space import NullSpacePolicy
from fault_tolerant_planner.core.policy_search import (
    evaluate_policy, evaluate_run, evaluate_zero, OBJECTIVES, policy_grid, RunFigures,
    search_policy, try_policies)
from fault_tolerant_planner.core.scenario import Scenario
from fault_tolerant_planner.core.sweep import free_run
from fault_tolerant_planner.tools.pipeline import direct_lock, NoFit, unknown_lock
import numpy as np

CHOICES = ('mean', 'worst')


def _c_table_row(scenario: Scenario, name: str, table: np.ndarray, candidates: tuple,
                 weights: np.ndarray, zero: RunFigures, seconds: float) -> RunFigures:
    """Evaluate a c(t) table (N + 1,) as one row."""
    path, q0 = scenario.path(), scenario.start_configuration
    started = time.perf_counter()
    figures = evaluate_run(scenario.arm, path, q0, free_run(scenario.arm, path, q0, table),
                           candidates, weights, scenario.position_threshold, name=name,
                           uncompensated=zero.sweeps, zero_check=zero.check)
    return replace(figures, planning_time_s=seconds + time.perf_counter() - started)


def _unavailable(name: str, reason: str, zero: RunFigures) -> RunFigures:
    """Return a row for a method that does not apply, with c0's figures blanked."""
    blank = float('nan')
    return replace(zero, name=name, mean_jump=blank, worst_jump=blank,
                   mean_per_joint=np.full_like(zero.mean_per_joint, blank),
                   mean_added_jump=blank, worst_added_jump=blank, min_manipulability=blank,
                   check=None, fallback=reason, planning_time_s=0.0, sweeps=None, run=None,
                   w=None)


def compare_methods(scenario: Scenario, candidates: tuple[int, ...], *,
                    weights: np.ndarray | None = None) -> list[RunFigures]:
    """
    Evaluate every method for an unexpected lock of any of ``candidates``.

    :param candidates: joint indices whose lock is considered.
    :param weights: weight per candidate (default equal), shape (K,).
    :return: one :class:`RunFigures` per method, c0 first.
    """
    arm, path, q0 = scenario.arm, scenario.path(), scenario.start_configuration
    threshold = scenario.position_threshold
    weights = np.full(len(candidates), 1.0 / len(candidates)) if weights is None else (
        np.asarray(weights, dtype=float) / np.sum(weights))
    started = time.perf_counter()
    zero = evaluate_zero(arm, path, q0, candidates, weights, threshold)
    # The c0 row itself is feasible only if it passes every check.
    rows = [replace(zero, planning_time_s=time.perf_counter() - started, zero_check=None)]
    if len(candidates) == 1:
        started = time.perf_counter()
        try:
            paper = unknown_lock(replace(scenario, lock_joint=arm.joint_names[candidates[0]]))
            rows.append(_c_table_row(scenario, 'paper', paper.fit.function(path.times),
                                     candidates, weights, zero,
                                     time.perf_counter() - started))
        except NoFit as exc:
            rows.append(_unavailable('paper', f'no fit: {exc}', zero))
    else:
        rows.append(_unavailable('paper', 'the paper fits one joint', zero))
    started = time.perf_counter()
    direct = direct_lock(scenario, list(candidates), uncompensated=zero.sweeps)
    rows.append(_c_table_row(scenario, 'direct', direct.function(path.times), candidates,
                             weights, zero, time.perf_counter() - started))
    if len(candidates) == 1:
        started = time.perf_counter()
        exclude = evaluate_policy(arm, path, q0, NullSpacePolicy(candidates, weights),
                                  threshold, zero=zero, name='exclude')
        rows.append(replace(exclude, planning_time_s=time.perf_counter() - started))
    else:
        rows.append(_unavailable('exclude', 'one candidate only', zero))
    started = time.perf_counter()
    tried = try_policies(arm, path, q0, policy_grid(candidates, weights), threshold)
    grid_s = time.perf_counter() - started
    for objective in OBJECTIVES:
        found = search_policy(arm, path, q0, candidates, weights, threshold, objective,
                              zero=zero, tried=tried)
        label = f'null space ({objective})'
        rows.append(replace(found, name=label if found.policy is None
                            else f'{label}: {found.policy.name}',
                            planning_time_s=found.planning_time_s + grid_s))
    return rows


def best_method(rows: list[RunFigures], objective: str) -> RunFigures:
    """Return the feasible row with the lowest mean or worst jump (c0 if none beats it)."""
    if objective not in CHOICES:
        raise ValueError(f'objective must be one of {CHOICES}, got {objective!r}')
    usable = [row for row in rows if row.feasible and not row.fallback] or rows[:1]
    return min(usable, key=lambda row: row.objective(objective, rows[0]))


def row_json(row: RunFigures, zero: RunFigures) -> dict:
    """One method as the JSON of ``ftplanner methods --json``."""
    def reduction(value: float, base: float) -> float | None:
        return None if not np.isfinite(value) or base == 0 else 1.0 - value / base

    policy = row.policy
    return {'name': row.name, 'mean_jump_rad_s': _finite(row.mean_jump),
            'worst_jump_rad_s': _finite(row.worst_jump),
            'mean_reduction': reduction(row.mean_jump, zero.mean_jump),
            'worst_reduction': reduction(row.worst_jump, zero.worst_jump),
            'mean_added_jump_rad_s': _finite(row.mean_added_jump),
            'worst_added_jump_rad_s': _finite(row.worst_added_jump),
            'mean_added_reduction': reduction(row.mean_added_jump, zero.mean_added_jump),
            'worst_added_reduction': reduction(row.worst_added_jump, zero.worst_added_jump),
            'feasible': bool(row.feasible and not row.fallback),
            'reason': row.fallback or row.reason,
            'min_manipulability': _finite(row.min_manipulability),
            'planning_time_s': row.planning_time_s,
            'policy': None if policy is None else {
                'candidates': list(policy.candidates), 'weights': policy.weights.tolist(),
                'risk': policy.risk, 'share': policy.share}}


def _finite(value: float) -> float | None:
    """JSON has no nan: None instead."""
    return float(value) if np.isfinite(value) else None


def format_methods(rows: list[RunFigures], best: RunFigures, joints: list[str]) -> str:
    """Return the table ``ftplanner methods`` prints."""
    zero = rows[0]
    lines = [f'lock of any of {", ".join(joints)} at every step; jumps in rad/s (eq. 14), '
             '"added": the jump less the step the lock-free run makes anyway']
    header = ('method', 'mean', 'worst', 'mean red.', 'worst red.', 'added mean red.',
              'added worst red.', 'w_min', 'time', 'feasible')
    table = [header]
    for row in rows:
        item = row_json(row, zero)
        table.append((row.name, _num(row.mean_jump), _num(row.worst_jump),
                      _pct(item['mean_reduction']), _pct(item['worst_reduction']),
                      _pct(item['mean_added_reduction']), _pct(item['worst_added_reduction']),
                      _num(row.min_manipulability, '.4g'), f'{row.planning_time_s:.2f} s',
                      'yes' if item['feasible'] else f'no: {item["reason"]}'))
    widths = [max(len(r[i]) for r in table[:]) for i in range(len(header) - 1)]
    for r in table:
        lines.append(' | '.join(c.ljust(w) for c, w in zip(r[:-1], widths)) + ' | ' + r[-1])
    lines.append(f'best: {best.name}')
    return '\n'.join(lines)


def _num(value: float, spec: str = '.4e') -> str:
    return 'n/a' if not np.isfinite(value) else format(value, spec)


def _pct(value: float | None) -> str:
    return 'n/a' if value is None else f'{value:.1%}'
