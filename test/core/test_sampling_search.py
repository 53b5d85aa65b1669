"""The batched search with look-ahead finds what the one-step-per-round search finds."""

from fault_tolerant_planner.core.optimizer import contiguous_run
from fault_tolerant_planner.core.sampling import _search
import numpy as np
import pytest


def _plain_search(prelock_ok, jump_norm, feasible, batch_per_round):
    """Rank candidates a window per round, then bisect one step per round (reference)."""
    g_count, m = prelock_ok.shape
    known = np.where(prelock_ok, 0, -1)
    order = np.argsort(np.where(prelock_ok, jump_norm, np.inf), axis=0)
    best, rank = np.full(m, -1), np.zeros(m, dtype=int)
    while True:
        open_steps = [j for j in range(m) if best[j] < 0 and rank[j] < g_count
                      and prelock_ok[order[rank[j], j], j]]
        if not open_steps:
            break
        for j in open_steps:
            picks = order[rank[j]:rank[j] + batch_per_round, j]
            picks = picks[prelock_ok[picks, j]]
            known[picks, j] = np.where(feasible[picks, j], 1, -1)
            for r in range(rank[j], min(rank[j] + batch_per_round, g_count)):
                if known[order[r, j], j] == 1:
                    best[j] = order[r, j]
                    break
            rank[j] += batch_per_round
    ends = np.zeros((m, 2), dtype=int)
    for j in np.flatnonzero(best >= 0):
        lo, hi = contiguous_run(prelock_ok[:, j], best[j])
        for side, bad in enumerate((lo - 1, hi + 1)):
            good = best[j]
            while abs(bad - good) > 1:
                mid = (good + bad) // 2
                if known[mid, j] == 0:
                    known[mid, j] = 1 if feasible[mid, j] else -1
                good, bad = (mid, bad) if known[mid, j] == 1 else (good, mid)
            ends[j, side] = good
    return best, ends


@pytest.mark.parametrize('seed', range(12))
@pytest.mark.parametrize('batch_per_round', [1, 4])
def test_lookahead_search_equals_plain_search(seed, batch_per_round):
    rng = np.random.default_rng(seed)
    g_count, m = int(rng.integers(5, 120)), int(rng.integers(1, 9))
    c = np.linspace(-1, 1, g_count)[:, None]
    centre, width = rng.uniform(-0.5, 0.5, m), rng.uniform(0.05, 0.9, m)
    prelock_ok = np.abs(c - centre) < width * rng.uniform(1.0, 1.6, m)
    feasible = np.abs(c - centre) < width
    if seed % 3 == 0:
        feasible &= rng.random((g_count, m)) > 0.1      # not an interval
    if seed % 4 == 1:
        feasible[:, 0] = False                         # nothing feasible at one step
    feasible &= prelock_ok
    jump_norm = np.abs(c - centre - rng.normal(scale=0.2, size=m)) + rng.random((g_count, m))
    best, ends = _search(prelock_ok, jump_norm, lambda ci, fi: feasible[ci, fi],
                         batch_per_round)
    want_best, want_ends = _plain_search(prelock_ok, jump_norm, feasible, batch_per_round)
    np.testing.assert_array_equal(best, want_best)
    np.testing.assert_array_equal(ends[best >= 0], want_ends[want_best >= 0])
