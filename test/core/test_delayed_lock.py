"""The step-by-step closed-loop model: d = 0, K = 0 is the ordinary lock; delay and feedback."""

from fault_tolerant_planner.core.delayed_lock import simulate_loop
from fault_tolerant_planner.core.online_planner import DEFAULT_GAIN
from fault_tolerant_planner.core.trajectory import simulate
import numpy as np


def test_no_delay_no_feedback_is_the_ordinary_lock(scenario_43):
    sc = scenario_43
    path = sc.path()
    c = -5e-4 * np.sin(np.pi * path.times / path.duration)
    loop = simulate_loop(sc.arm, path, sc.start_configuration, c, locked=(1,), lock_step=120)
    run = simulate(sc.arm, path, sc.start_configuration, c, locked=(1,), lock_step=120)
    np.testing.assert_allclose(loop.qd, run.qd, atol=1e-15)
    np.testing.assert_allclose(loop.q, run.q, atol=1e-13)
    np.testing.assert_allclose(loop.jump, run.jump, atol=1e-15)
    np.testing.assert_allclose(loop.max_deviation, run.max_deviation, atol=1e-13)
    free = simulate_loop(sc.arm, path, sc.start_configuration, c)
    np.testing.assert_allclose(free.q, simulate(sc.arm, path, sc.start_configuration, c).q,
                               atol=1e-13)


def test_a_delay_moves_the_end_effector_off_the_path(scenario_43):
    sc = scenario_43
    path = sc.path()
    c = np.zeros(path.n_steps + 1)
    runs = [simulate_loop(sc.arm, path, sc.start_configuration, c, locked=(1,),
                          lock_step=120, delay_steps=d) for d in (0, 2, 6)]
    deviations = [r.max_deviation.max() for r in runs]
    assert deviations[0] < deviations[1] < deviations[2]
    for r in runs:
        assert r.applied[121:, 1].max() == 0.0 and np.all(r.q[120:, 1] == r.q[120, 1])
        np.testing.assert_allclose(r.lock_jump[1], -r.qd[120, 1])


def test_feedback_keeps_the_deviation_under_a_millimetre_and_the_jump(scenario_43):
    sc = scenario_43
    path = sc.path()
    c = -5e-4 * np.sin(np.pi * path.times / path.duration)
    for lock in (None, 40, 120, 200):
        kwargs = {} if lock is None else {'locked': (1,), 'lock_step': lock}
        open_loop = simulate_loop(sc.arm, path, sc.start_configuration, c, **kwargs)
        closed = simulate_loop(sc.arm, path, sc.start_configuration, c, gain=DEFAULT_GAIN,
                               **kwargs)
        assert open_loop.max_deviation.max() > 5e-3
        assert closed.max_deviation.max() <= 1e-3
        if lock is not None:
            np.testing.assert_allclose(np.linalg.norm(closed.jump),
                                       np.linalg.norm(open_loop.jump), rtol=0.05)
