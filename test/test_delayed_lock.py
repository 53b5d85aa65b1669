"""A late switch: d = 0 is the ordinary lock; a delay costs deviation."""

import numpy as np

from fault_tolerant_planner.core.delayed_lock import simulate_delayed_switch
from fault_tolerant_planner.core.trajectory import simulate


def test_no_delay_is_the_ordinary_lock(scenario_43):
    sc = scenario_43
    path = sc.path()
    c = -5e-4 * np.sin(np.pi * path.times / path.duration)
    late = simulate_delayed_switch(sc.arm, path, sc.start_configuration, c, (1,), 120, 0)
    run = simulate(sc.arm, path, sc.start_configuration, c, locked=(1,), lock_step=120)
    np.testing.assert_allclose(late.commanded[:-1], run.qd[:-1], atol=1e-15)
    np.testing.assert_allclose(late.switch_jump, run.jump, atol=1e-15)
    np.testing.assert_allclose(late.max_deviation, run.max_deviation, atol=1e-14)


def test_a_delay_moves_the_end_effector_off_the_path(scenario_43):
    sc = scenario_43
    path = sc.path()
    c = np.zeros(path.n_steps + 1)
    runs = [simulate_delayed_switch(sc.arm, path, sc.start_configuration, c, (1,), 120, d)
            for d in (0, 2, 6)]
    # During the delay the locked joint's share of the motion is missing (eq. 5-6).
    deviations = [r.max_deviation.max() for r in runs]
    assert deviations[0] < deviations[1] < deviations[2]
    # The locked joint's velocity drops to zero at the lock whatever the delay.
    for r in runs:
        assert r.applied[121:, 1].max() == 0.0
        np.testing.assert_allclose(r.lock_jump[1], -r.commanded[120, 1])
