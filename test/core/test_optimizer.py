"""Section 3.2 search: feasibility against full runs, grid minimum, refinement, Section 4.2."""

from fault_tolerant_planner.core.optimizer import evaluate_grid, optimize_constant_c
from fault_tolerant_planner.core.trajectory import check_limits, simulate
import numpy as np
import pytest


def _feasible_by_full_run(arm, path, q0, c, lock_step, threshold):
    run = simulate(arm, path, q0, c, locked=(1,), lock_step=lock_step)
    return bool(np.all(run.max_deviation <= threshold) and check_limits(arm, run).ok)


def test_grid_feasibility_agrees_with_full_runs(scenario_42):
    sc = scenario_42
    path = sc.path()
    grid = np.linspace(-1.2e-3, 1.2e-3, 13)
    candidates, after = evaluate_grid(sc.arm, path, sc.start_configuration, (1,), 200, grid,
                                      sc.position_threshold)
    for k, c in enumerate(grid):
        assert after.feasible[k] == _feasible_by_full_run(sc.arm, path, sc.start_configuration,
                                                          c, 200, sc.position_threshold)
        run = simulate(sc.arm, path, sc.start_configuration, c, locked=(1,), lock_step=200)
        np.testing.assert_allclose(candidates.jump[k, 0], run.jump, atol=1e-14)
        np.testing.assert_allclose(after.max_deviation[k], run.max_deviation, atol=1e-14)
    assert after.feasible.any() and not after.feasible.all()


def test_section_4_2_optimum(scenario_42):
    sc = scenario_42
    path = sc.path()
    result = optimize_constant_c(sc.arm, path, sc.start_configuration, (1,), sc.lock_step,
                                 sc.c_search.grid(), sc.position_threshold)
    assert result.success
    assert result.reduction >= 0.90
    assert np.all(result.max_deviation <= sc.position_threshold)
    # The optimum is the feasible grid minimum, or better.
    best_grid = result.grid_jump_norm[result.grid_feasible].min()
    assert result.jump_norm <= best_grid + 1e-15
    lo, hi = result.feasible_interval
    assert lo < result.c < hi and lo < 0.0 < hi
    # Re-running with the reported c gives the reported jump.
    run = simulate(sc.arm, path, sc.start_configuration, result.c, locked=(1,),
                   lock_step=sc.lock_step)
    np.testing.assert_allclose(run.jump, result.jump, atol=1e-14)
    assert _feasible_by_full_run(sc.arm, path, sc.start_configuration, result.c,
                                 sc.lock_step, sc.position_threshold)


def test_nothing_feasible_reports_failure(scenario_42):
    sc = scenario_42
    result = optimize_constant_c(sc.arm, sc.path(), sc.start_configuration, (1,),
                                 sc.lock_step, np.array([0.0, 1e-3]), np.full(3, 1e-4))
    assert not result.success and 'no grid value' in result.reason
    assert result.c == 0.0
    assert result.jump_norm == pytest.approx(np.linalg.norm(result.jump_uncompensated))
