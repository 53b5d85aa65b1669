"""
Offline benchmarks: the compiled core against its numpy predecessor and per-run code.

Three figures, each next to two references measured in the same process: "before", the same
call on the batched numpy rate law the package used before its compiled kernels became the
one implementation (``bench/numpy_rate_law.py``, swapped into the package's modules), and a
straightforward baseline:

1. Section 4.3 sampling: the optimal c at 40 failure times over the scenario's c grid with
   feasibility checked (``sample_optimal_c`` as in ``tools.pipeline.unknown_lock``). Baseline:
   one ``trajectory.simulate`` + ``check_limits`` + deviation check per (t_f, c) pair, timed on
   a random subset of pairs and extrapolated to all of them.
2. Section 4.4 sweep: ``sweep.lock_sweep`` with a lock at each of the 240 control steps.
   Baseline: one ``simulate`` per lock step (all of them, or a subset extrapolated).
3. One planner tick: ``resolved_rate.rate_terms`` at a single configuration, as the planner
   calls it (the compiled kernel; "before": the plain-numpy single-configuration path), all
   joints healthy and with joint 2 locked; also its first call on a new model, which builds
   the model's cached constants (the kernels are compiled or loaded once per process by
   ``rate_kernel.warm_up``, timed as well). Baseline: explicit
   4 x 4 forward kinematics, ``numpy.linalg.pinv`` and the gradient from the n x n Jacobian
   derivative.

Usage: ``python bench/bench_offline.py [--quick]``. Times are wall-clock
(:func:`time.perf_counter`) after a warm-up; the offline figures are the best of a few
repetitions, the tick figures the median and 90th percentile of single calls.
"""

import argparse
import os
from pathlib import Path
import sys
import time

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from fault_tolerant_planner.core import kinematics  # noqa: E402
from fault_tolerant_planner.core.joint_lock import healthy_mask  # noqa: E402
from fault_tolerant_planner.core.manipulability import (  # noqa: E402
    manipulability_with_gradient)
from fault_tolerant_planner.core.rate_kernel import warm_up  # noqa: E402
from fault_tolerant_planner.core.resolved_rate import rate_terms  # noqa: E402
from fault_tolerant_planner.core.sampling import (  # noqa: E402
    sample_lock_steps, sample_optimal_c)
from fault_tolerant_planner.core.scenario import load_scenario  # noqa: E402
from fault_tolerant_planner.core.sweep import lock_sweep  # noqa: E402
from fault_tolerant_planner.core.trajectory import check_limits, simulate  # noqa: E402
import numpy as np  # noqa: E402
import numpy_rate_law  # noqa: E402

SCENARIO = ROOT / 'config' / 'scenario_4_3.yaml'
HEADER = ('task', 'ours', 'before (numpy)', 'baseline', 'ratio', 'target', 'met?')


def best_of(function, repeat: int) -> float:
    """Shortest wall time of ``repeat`` calls of ``function`` after one warm-up call, s."""
    function()
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def per_call(function, arguments: list) -> np.ndarray:
    """Wall time of each call ``function(*a)`` for a in ``arguments``, s, shape (len,)."""
    times = np.empty(len(arguments))
    for k, args in enumerate(arguments):
        start = time.perf_counter()
        function(*args)
        times[k] = time.perf_counter() - start
    return times


def baseline_pair(scenario, path, locked, lock_step: int, c: float) -> bool:
    """Feasibility of one (c, t_f) pair from a full recorded run (the per-run baseline)."""
    run = simulate(scenario.arm, path, scenario.start_configuration, c, locked=locked,
                   lock_step=lock_step)
    limits = check_limits(scenario.arm, run)
    finite = np.isfinite(run.qd).all()
    return bool(limits.ok and finite
                and (run.max_deviation <= scenario.position_threshold).all())


def with_before(function, repeat: int) -> tuple[float, float]:
    """Best time of ``function`` (s), and the same on the numpy rate law swapped in."""
    ours = best_of(function, repeat)
    with numpy_rate_law.swapped_in():
        before = best_of(function, repeat)
    return ours, before


def bench_sampling(scenario, quick: bool) -> tuple[float, float, float, str]:
    """Return the sampling time, before, the extrapolated baseline time (s) and its label."""
    path = scenario.path()
    locked = (scenario.lock_index,)
    steps = sample_lock_steps(path.n_steps, scenario.sampling.failure_times)
    grid = scenario.c_search.grid()

    def ours():
        sample_optimal_c(scenario.arm, path, scenario.start_configuration, locked, steps, grid,
                         scenario.position_threshold)

    ours_time, before = with_before(ours, 1 if quick else 3)
    runs = 4 if quick else 24
    rng = np.random.default_rng(43)
    pairs = [(int(rng.choice(steps)), float(rng.choice(grid))) for _ in range(runs)]
    baseline_pair(scenario, path, locked, *pairs[0])
    times = per_call(lambda f, c: baseline_pair(scenario, path, locked, f, c), pairs)
    total = len(steps) * len(grid)
    label = f'per-run loop, extrapolated from {runs} runs to {len(steps)} x {len(grid)}'
    return ours_time, before, float(times.mean() * total), label


def bench_sweep(scenario, quick: bool) -> tuple[float, float, float, str]:
    """Return the sweep time, before, the baseline time (s, measured or extrapolated), label."""
    path = scenario.path()
    locked = (scenario.lock_index,)
    c_of_t = np.zeros(path.n_steps + 1)
    q0 = scenario.start_configuration

    def ours():
        lock_sweep(scenario.arm, path, q0, c_of_t, locked)

    ours_time, before = with_before(ours, 1 if quick else 5)
    steps = np.arange(1, path.n_steps + 1)
    if not quick:
        probe = per_call(lambda f: simulate(scenario.arm, path, q0, c_of_t, locked=locked,
                                            lock_step=f), [(int(f),) for f in steps[:3]])
        if probe.mean() * len(steps) < 60.0:
            start = time.perf_counter()
            for f in steps:
                simulate(scenario.arm, path, q0, c_of_t, locked=locked, lock_step=int(f))
            return (ours_time, before, time.perf_counter() - start,
                    f'{len(steps)} simulate calls')
    runs = 4 if quick else 12
    subset = np.random.default_rng(44).choice(steps, runs, replace=False)
    times = per_call(lambda f: simulate(scenario.arm, path, q0, c_of_t, locked=locked,
                                        lock_step=f), [(int(f),) for f in subset])
    label = f'simulate per lock step, extrapolated from {runs} runs to {len(steps)}'
    return ours_time, before, float(times.mean() * len(steps)), label


def baseline_tick(model, q: np.ndarray, xd: np.ndarray, healthy: np.ndarray):
    """
    Rate terms of one configuration computed the straightforward way.

    Explicit 4 x 4 link matrices, J^+ from :func:`numpy.linalg.pinv` and the gradient of w from
    the n x n Jacobian derivative (Hessian) contraction.
    """
    def rot_z(t):
        c, s = np.cos(t), np.sin(t)
        return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])

    def rot_x(t):
        c, s = np.cos(t), np.sin(t)
        return np.array([[1.0, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])

    def shift(x, y, z):
        m = np.eye(4)
        m[:3, 3] = x, y, z
        return m

    n = model.n_joints
    pose = np.eye(4)
    axes, origins = np.empty((n, 3)), np.empty((n, 3))
    for i in range(n):
        theta = q[i] + model.theta[i]
        if model.convention == 'standard':
            axes[i], origins[i] = pose[:3, 2], pose[:3, 3]
            pose = pose @ rot_z(theta) @ shift(0, 0, model.d[i]) @ shift(model.a[i], 0, 0) \
                @ rot_x(model.alpha[i])
        else:
            pose = pose @ rot_x(model.alpha[i]) @ shift(model.a[i], 0, 0) @ rot_z(theta) \
                @ shift(0, 0, model.d[i])
            axes[i], origins[i] = pose[:3, 2], pose[:3, 3]
    end = pose[:3, 3] + pose[:3, :3] @ model.tool
    jacobian = np.cross(axes, end - origins).T
    frames = kinematics.JointFrames(axes=axes, origins=origins, end_effector=end,
                                    rotation=pose[:3, :3])
    hessian = kinematics.position_jacobian_derivative(frames, jacobian)
    reduced = jacobian[:, healthy]
    manip = manipulability_with_gradient(reduced, hessian[:, healthy][:, :, healthy])
    pinv = np.linalg.pinv(reduced)
    task, null = np.zeros(n), np.zeros(n)
    task[healthy] = pinv @ xd
    null[healthy] = manip.gradient - pinv @ (reduced @ manip.gradient)
    return task, null, manip.w, end


def first_tick(scenario) -> float:
    """Wall time of the first ``rate_terms`` call on a newly loaded arm model, s."""
    model = load_scenario(SCENARIO).arm
    healthy = healthy_mask(model.n_joints, ())
    start = time.perf_counter()
    rate_terms(model, scenario.start_configuration, np.array([0.01, 0.0, 0.0]), healthy)
    return time.perf_counter() - start


def bench_tick(scenario, locked: tuple[int, ...], calls: int
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-call times (s) of ``rate_terms``, before, and of the baseline at ``calls`` points."""
    model = scenario.arm
    healthy = healthy_mask(model.n_joints, locked)
    rng = np.random.default_rng(45)
    q = scenario.start_configuration + rng.normal(scale=0.3, size=(calls, model.n_joints))
    xd = rng.normal(scale=0.05, size=(calls, 3))
    for k in range(min(calls, 50)):
        ours, base = rate_terms(model, q[k], xd[k], healthy), baseline_tick(
            model, q[k], xd[k], healthy)
        scale = max(np.abs(base[1]).max(), 1e-300)
        if not (np.allclose(ours.task, base[0], rtol=1e-8, atol=1e-12)
                and np.allclose(ours.null, base[1], rtol=1e-6, atol=1e-9 * scale)):
            raise RuntimeError('rate_terms and the baseline disagree')
    arguments = [(model, q[k], xd[k], healthy) for k in range(calls)]
    for function in (rate_terms, numpy_rate_law.rate_terms, baseline_tick):
        per_call(function, arguments[:50])
    return (per_call(rate_terms, arguments), per_call(numpy_rate_law.rate_terms, arguments),
            per_call(baseline_tick, arguments))


def main(argv=None) -> int:
    """Run the benchmarks and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--quick', action='store_true',
                        help='one repetition and small baselines (a smoke run)')
    args = parser.parse_args(argv)
    loaded = warm_up()
    scenario = load_scenario(SCENARIO)
    rows, notes = [], []

    ours, before, base, label = bench_sampling(scenario, args.quick)
    rows.append(('4.3 sampling, 40 t_f x %d c' % len(scenario.c_search.grid()),
                 f'{ours:.3f} s', f'{before:.3f} s', f'{base:.1f} s', base / ours, '<= 1 s',
                 bool(ours <= 1.0)))
    notes.append(f'4.3 sampling baseline: {label}')
    ours, before, base, label = bench_sweep(scenario, args.quick)
    rows.append(('4.4 sweep, %d lock times' % scenario.path().n_steps, f'{ours:.3f} s',
                 f'{before:.3f} s', f'{base:.2f} s', base / ours, '<= 0.3 s',
                 bool(ours <= 0.3)))
    notes.append(f'4.4 sweep baseline: {label}')
    calls = 300 if args.quick else 3000
    first = first_tick(scenario)
    for name, locked in (('full', ()), ('joint 2 locked', (scenario.lock_index,))):
        times = bench_tick(scenario, locked, calls)
        (om, op), (pm, pp), (bm, bp) = ((np.median(t) * 1e6, np.percentile(t, 90) * 1e6)
                                        for t in times)
        rows.append((f'tick rate_terms, {name}', f'{om:.1f} us (p90 {op:.1f})',
                     f'{pm:.1f} us (p90 {pp:.1f})', f'{bm:.1f} us (p90 {bp:.1f})', bm / om,
                     '<= 50 us median', bool(om <= 50.0)))
    notes.append(f'tick: median and p90 over {calls} single calls each; first call on a new '
                 f'model {first * 1e6:.0f} us (builds its constants); kernels compiled or '
                 f'loaded from the cache in {loaded:.2f} s at the start of this process')
    notes.append('ratio: baseline / ours; before: the same call on bench/numpy_rate_law.py')

    widths = [max(len(HEADER[i]), *(len(_cell(r[i])) for r in rows))
              for i in range(len(HEADER))]
    print(' | '.join(h.ljust(w) for h, w in zip(HEADER, widths)))
    print('-+-'.join('-' * w for w in widths))
    for row in rows:
        print(' | '.join(_cell(v).ljust(w) for v, w in zip(row, widths)))
    print()
    for note in notes:
        print(note)
    load = os.getloadavg()[0] if hasattr(os, 'getloadavg') else float('nan')
    print(f'{os.cpu_count()} CPUs, load average {load:.2f} at the end'
          + (' (quick run: fewer repetitions)' if args.quick else ''))
    return 0


def _cell(value) -> str:
    """Table cell text."""
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    if isinstance(value, float):
        return f'{value:.1f}x'
    return str(value)


if __name__ == '__main__':
    sys.exit(main())
