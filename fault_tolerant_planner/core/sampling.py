"""A-priori failure information: the optimal constant c at m sampled lock times (Section 3.3).

All G grid values of c are run lock-free once (:func:`prelock_runs`); the jump of every (c, f)
pair then costs one batched evaluation. The optimum at each f is the feasible pair with the
smallest jump. Feasibility after the lock needs a run to the end for each pair checked, so pairs
are checked in order of increasing jump, all lock steps at once, until each has a feasible one
(usually the first). The feasible interval [c_min, c_max] around the optimum is then found by
bisection on the grid (about log2 G batched rounds), which assumes that the feasible set is
an interval there; ``exhaustive=True`` checks every pair instead.
"""

from dataclasses import dataclass

import numpy as np

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.feasibility import (
    check_after_lock, lock_candidates, prelock_runs)
from fault_tolerant_planner.core.joint_lock import healthy_mask
from fault_tolerant_planner.core.optimizer import contiguous_run
from fault_tolerant_planner.core.path import TaskPath


@dataclass(frozen=True)
class SampleSet:
    """Optimal c at each sampled lock time.

    :ivar times: t_f, shape (m,), s.  :ivar lock_steps: f, shape (m,).
    :ivar c: optimal c (0 where nothing is feasible), shape (m,), rad^2/(m^3 s).
    :ivar jump_norm: jump with the optimal c, shape (m,), rad/s.
    :ivar jump_norm_uncompensated: jump with c = 0, shape (m,), rad/s.
    :ivar feasible_interval: [c_min, c_max] around the optimum, shape (m, 2) (nan if none).
    :ivar has_feasible: shape (m,).
    :ivar grid: the c grid, shape (G,).  :ivar grid_jump_norm: f(c, t_f), shape (G, m), rad/s.
    :ivar grid_feasible: shape (G, m), only with ``exhaustive=True`` (else None).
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
    if exhaustive:
        gi, fi = np.meshgrid(np.arange(g_count), np.arange(m), indexing='ij')
        grid_feasible = check(gi.ravel(), fi.ravel()).reshape(g_count, m)
        known = np.where(grid_feasible, 1, -1)
    else:
        known = np.where(cand.prelock_ok, 0, -1)     # 1 feasible, -1 not, 0 unchecked
    best = np.full(m, -1)
    order = np.argsort(np.where(cand.prelock_ok, cand.jump_norm, np.inf), axis=0)
    for j in range(m):
        ok = np.flatnonzero(known[order[:, j], j] == 1)
        if exhaustive and ok.size:
            best[j] = order[ok[0], j]
    rank = np.zeros(m, dtype=int)
    while not exhaustive:
        open_steps = [j for j in range(m) if best[j] < 0 and rank[j] < g_count
                      and cand.prelock_ok[order[rank[j], j], j]]
        if not open_steps:
            break
        ci, fi = [], []
        for j in open_steps:
            picks = order[rank[j]:rank[j] + batch_per_round, j]
            picks = picks[cand.prelock_ok[picks, j]]
            ci.extend(picks)
            fi.extend([j] * len(picks))
        result = check(np.array(ci), np.array(fi))
        known[ci, fi] = np.where(result, 1, -1)
        for j in open_steps:
            for r in range(rank[j], min(rank[j] + batch_per_round, g_count)):
                if known[order[r, j], j] == 1:
                    best[j] = order[r, j]
                    break
            rank[j] += batch_per_round
    interval = np.full((m, 2), np.nan)
    if exhaustive:
        for j in np.flatnonzero(best >= 0):
            lo, hi = contiguous_run(grid_feasible[:, j], best[j])
            interval[j] = c_grid[lo], c_grid[hi]
    else:
        interval = _bisect_intervals(known, best, cand.prelock_ok, check, c_grid)
    has = best >= 0
    pick = np.where(has, best, zero)
    steps = np.arange(m)
    return SampleSet(
        times=path.times[lock_steps], lock_steps=lock_steps,
        c=np.where(has, c_grid[pick], 0.0), jump_norm=cand.jump_norm[pick, steps],
        jump_norm_uncompensated=cand.jump_norm[zero], feasible_interval=interval,
        has_feasible=has, grid=c_grid, grid_jump_norm=cand.jump_norm,
        grid_feasible=grid_feasible)


def _bisect_intervals(known: np.ndarray, best: np.ndarray, prelock_ok: np.ndarray, check,
                      c_grid: np.ndarray) -> np.ndarray:
    """Ends of the feasible grid interval around each optimum, by batched bisection."""
    m = known.shape[1]
    interval = np.full((m, 2), np.nan)
    # Per lock step and side: (last known good, first known bad) grid indices.
    good = np.tile(best[:, None], (1, 2))
    bad = np.empty((m, 2), dtype=int)
    for j in np.flatnonzero(best >= 0):
        lo, hi = contiguous_run(prelock_ok[:, j], best[j])
        bad[j] = lo - 1, hi + 1
    active = best >= 0
    while True:
        gap = np.abs(bad - good) > 1
        gap &= active[:, None]
        if not gap.any():
            break
        js, sides = np.nonzero(gap)
        mids = (good[js, sides] + bad[js, sides]) // 2
        unknown = known[mids, js] == 0
        if unknown.any():
            result = check(mids[unknown], js[unknown])
            known[mids[unknown], js[unknown]] = np.where(result, 1, -1)
        feasible = known[mids, js] == 1
        good[js[feasible], sides[feasible]] = mids[feasible]
        bad[js[~feasible], sides[~feasible]] = mids[~feasible]
    for j in np.flatnonzero(active):
        interval[j] = c_grid[good[j, 0]], c_grid[good[j, 1]]
    return interval
