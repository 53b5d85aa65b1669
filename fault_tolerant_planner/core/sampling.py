"""
A-priori failure information: the optimal constant c at m sampled lock times (Section 3.3).

All G grid values of c are run lock-free once (:func:`prelock_runs`); the jump of every (c, f)
pair then costs one batched evaluation. The optimum at each f is the feasible pair with the
smallest jump. Feasibility after the lock needs a run to the end for each pair checked, so pairs
are checked in order of increasing jump, all lock steps at once, until each has a feasible one
(usually the first). The feasible interval [c_min, c_max] around the optimum is then found by
bisection on the grid, which assumes that the feasible set is an interval there;
``exhaustive=True`` checks every pair instead. Each batched round also checks the values that
the next few bisection steps may need, so about log2(G) / 3 rounds suffice (see
:func:`_search`); the result is that of the plain one-step-per-round search.
"""

from dataclasses import dataclass

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.feasibility import (
    check_after_lock, lock_candidates, prelock_runs)
from fault_tolerant_planner.core.joint_lock import healthy_mask
from fault_tolerant_planner.core.optimizer import contiguous_run
from fault_tolerant_planner.core.path import TaskPath
import numpy as np


@dataclass(frozen=True)
class SampleSet:
    """
    Optimal c at each sampled lock time.

    :ivar times: t_f, shape (m,), s.  :ivar lock_steps: f, shape (m,).
    :ivar c: optimal c (0 where nothing is feasible), shape (m,), rad^2/(m^3 s).
    :ivar jump_norm: jump with the optimal c, shape (m,), rad/s.
    :ivar jump_norm_uncompensated: jump with c = 0, shape (m,), rad/s.
    :ivar feasible_interval: [c_min, c_max] around the optimum, shape (m, 2) (nan if none).
    :ivar has_feasible: shape (m,).
    :ivar grid: the c grid, shape (G,).  :ivar grid_jump_norm: f(c, t_f), shape (G, m), rad/s.
    :ivar grid_feasible: shape (G, m), only with ``exhaustive=True`` (else None).
    :ivar success: at least one sampled lock time has a feasible c.
    :ivar reason: why not, or which lock times have none, in one line (``''`` if all have).
    """

    times: np.ndarray
    lock_steps: np.ndarray
    c: np.ndarray
    jump_norm: np.ndarray
    jump_norm_uncompensated: np.ndarray
    feasible_interval: np.ndarray
    has_feasible: np.ndarray
    grid: np.ndarray
    grid_jump_norm: np.ndarray
    grid_feasible: np.ndarray | None = None
    success: bool = True
    reason: str = ''


def sample_lock_steps(n_steps: int, count: int) -> np.ndarray:
    """``count`` lock steps spread uniformly over 1..N-1, shape (count,)."""
    if not 1 <= count <= n_steps - 1:
        raise ValueError(f'between 1 and {n_steps - 1} failure times can be sampled')
    return np.unique(np.round(np.linspace(1, n_steps - 1, count)).astype(int))


def sample_optimal_c(model: ArmModel, path: TaskPath, q0: np.ndarray, locked: tuple[int, ...],
                     lock_steps: np.ndarray, c_grid: np.ndarray, threshold: np.ndarray,
                     *, exhaustive: bool = False, batch_per_round: int = 4) -> SampleSet:
    """Optimal constant c at each lock step (Section 3.2 applied at each sample of 3.3)."""
    c_grid = np.asarray(c_grid, dtype=float)
    lock_steps = np.asarray(lock_steps, dtype=int)
    healthy = healthy_mask(model.n_joints, locked)
    prelock = prelock_runs(model, path, q0, c_grid)
    cand = lock_candidates(model, path, prelock, healthy, lock_steps, threshold)
    g_count, m = cand.jump_norm.shape
    zero = int(np.argmin(np.abs(c_grid)))

    def check(c_index, step_index):
        return check_after_lock(model, path, prelock, cand, healthy, threshold,
                                c_index, step_index).feasible

    grid_feasible = None
    interval = np.full((m, 2), np.nan)
    if exhaustive:
        gi, fi = np.meshgrid(np.arange(g_count), np.arange(m), indexing='ij')
        grid_feasible = check(gi.ravel(), fi.ravel()).reshape(g_count, m)
        best = np.full(m, -1)
        order = np.argsort(np.where(cand.prelock_ok, cand.jump_norm, np.inf), axis=0)
        for j in range(m):
            ok = np.flatnonzero(grid_feasible[order[:, j], j])
            if ok.size:
                best[j] = order[ok[0], j]
                lo, hi = contiguous_run(grid_feasible[:, j], best[j])
                interval[j] = c_grid[lo], c_grid[hi]
    else:
        best, ends = _search(cand.prelock_ok, cand.jump_norm, check, batch_per_round)
        found = best >= 0
        interval[found] = c_grid[ends[found]]
    has = best >= 0
    pick = np.where(has, best, zero)
    steps = np.arange(m)
    times = path.times[lock_steps]
    reason = ''
    if not has.all():
        where = ('any' if not has.any() else
                 f'{int((~has).sum())} of the {m} sampled lock times (first t_f = '
                 f'{times[np.argmin(has)]:.2f} s)')
        reason = (f'no c in the grid [{c_grid.min():g}, {c_grid.max():g}] rad^2/(m^3 s) meets '
                  f'the position threshold and joint limits at {where}')
    return SampleSet(
        times=times, lock_steps=lock_steps,
        c=np.where(has, c_grid[pick], 0.0), jump_norm=cand.jump_norm[pick, steps],
        jump_norm_uncompensated=cand.jump_norm[zero], feasible_interval=interval,
        has_feasible=has, grid=c_grid, grid_jump_norm=cand.jump_norm,
        grid_feasible=grid_feasible, success=bool(has.any()), reason=reason)


def _search(prelock_ok: np.ndarray, jump_norm: np.ndarray, check, batch_per_round: int
            ) -> tuple[np.ndarray, np.ndarray]:
    """
    Optimum and feasible interval ends at each lock step, checking pairs in batched rounds.

    Per lock step the candidates are checked in order of increasing jump, ``batch_per_round``
    at a time, until one is feasible; then each end of its feasible grid interval is found by
    bisection between the optimum and the first grid value outside the pre-lock-feasible run.
    Each round also checks every grid value that the next ``_LOOKAHEAD`` bisection steps may
    test (on both outcomes), starting from the best unchecked candidate while the optimum is
    still open. Those extra checks only fill in feasibility values sooner, so the results are
    those of the plain search.

    :param prelock_ok: shape (G, m).  :param jump_norm: shape (G, m), rad/s.
    :param check: ``check(c_index, step_index)`` -> feasibility of those pairs, shape (K,).
    :return: optimum grid index per step (-1 if none is feasible), shape (m,), and grid
        indices of the interval ends, shape (m, 2).
    """
    g_count, m = prelock_ok.shape
    known = np.where(prelock_ok, 0, -1)              # 1 feasible, -1 not, 0 unchecked
    order = np.argsort(np.where(prelock_ok, jump_norm, np.inf), axis=0)
    best = np.full(m, -1)
    rank = np.zeros(m, dtype=int)
    ends = np.zeros((m, 2), dtype=int)
    sides = {}                                       # step -> [[good, bad], [good, bad]]
    while True:
        ranking = [j for j in range(m) if best[j] < 0 and rank[j] < g_count
                   and prelock_ok[order[rank[j], j], j]]
        pairs = set()
        for j in ranking:
            window = [int(c) for c in order[rank[j]:rank[j] + batch_per_round, j]
                      if prelock_ok[c, j]]
            pairs.update((c, j) for c in window if known[c, j] == 0)
            if known[window[0], j] >= 0:
                for good, bad in _sides(prelock_ok[:, j], window[0]):
                    pairs.update((c, j) for c in _probes(good, bad, known[:, j]))
        for j, pair in sides.items():
            for good, bad in pair:
                pairs.update((c, j) for c in _probes(good, bad, known[:, j]))
        if pairs:
            ci, fi = np.array(sorted(pairs)).T
            known[ci, fi] = np.where(check(ci, fi), 1, -1)
        elif not ranking:
            break
        for j in ranking:
            for r in range(rank[j], min(rank[j] + batch_per_round, g_count)):
                if known[order[r, j], j] == 1:
                    best[j] = order[r, j]
                    sides[j] = _sides(prelock_ok[:, j], best[j])
                    break
            rank[j] += batch_per_round
        for j, pair in sides.items():
            for side in pair:
                _advance(side, known[:, j])
    for j, pair in sides.items():
        ends[j] = pair[0][0], pair[1][0]
    return best, ends


_LOOKAHEAD = 3


def _sides(prelock_ok: np.ndarray, best: int) -> list[list[int]]:
    """Bisection brackets [good, bad] below and above ``best``, bounded by the pre-lock run."""
    lo, hi = contiguous_run(prelock_ok, best)
    return [[int(best), lo - 1], [int(best), hi + 1]]


def _probes(good: int, bad: int, known: np.ndarray) -> list[int]:
    """Unchecked grid indices among the next ``_LOOKAHEAD`` bisection steps of a bracket."""
    probes = []
    stack = [(good, bad, _LOOKAHEAD)]
    while stack:
        good, bad, depth = stack.pop()
        if abs(bad - good) <= 1 or depth == 0:
            continue
        mid = (good + bad) // 2
        state = known[mid]
        if state == 0:
            probes.append(mid)
            depth -= 1
        if state >= 0:
            stack.append((mid, bad, depth))
        if state <= 0:
            stack.append((good, mid, depth))
    return probes


def _advance(side: list[int], known: np.ndarray) -> None:
    """Move a bracket [good, bad] by bisection as far as the known values allow (in place)."""
    good, bad = side
    while abs(bad - good) > 1:
        mid = (good + bad) // 2
        if known[mid] == 0:
            break
        good, bad = (mid, bad) if known[mid] == 1 else (good, mid)
    side[:] = good, bad
