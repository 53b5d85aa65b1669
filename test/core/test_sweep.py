"""Section 4.4 sweep: single runs agree; the paper's averages before and after compensation."""

from fault_tolerant_planner.core.sweep import lock_sweep
from fault_tolerant_planner.core.trajectory import simulate
from fault_tolerant_planner.tools.pipeline import unknown_lock
import numpy as np
import pytest


def test_sweep_jumps_equal_single_runs(scenario_43):
    sc = scenario_43
    path = sc.path()
    c_of_t = -5e-4 * np.sin(np.pi * path.times / path.duration)
    sweep = lock_sweep(sc.arm, path, sc.start_configuration, c_of_t, (1,))
    assert len(sweep.times) == path.n_steps == 240
    for f in (1, 57, 120, 239, 240):
        run = simulate(sc.arm, path, sc.start_configuration, c_of_t, locked=(1,), lock_step=f)
        np.testing.assert_allclose(sweep.jump[f - 1], run.jump, atol=1e-14)
        np.testing.assert_allclose(sweep.max_deviation[f - 1], run.max_deviation, atol=1e-14)


def test_section_4_4_average_before_and_after(scenario_43):
    unknown = unknown_lock(scenario_43)
    before, after = unknown.sweep_before, unknown.sweep_after
    assert before.average_jump == pytest.approx(0.0172, rel=0.05)
    reduction = 1 - after.average_jump / before.average_jump
    assert reduction >= 0.75
    assert np.all(after.max_deviation <= scenario_43.position_threshold)
    # The fitted c_k(t) meets eq. (32).
    np.testing.assert_allclose(unknown.fit.function.polynomial([0.0, 12.0]), 0.0, atol=1e-15)
