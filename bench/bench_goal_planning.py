"""
Goal to verified plan, next to today's offline precompute, in one process.

For four tasks, all from the Section 4.3 start configuration, it times

* ``tools.pipeline.precompute`` (the library call ``ftplanner precompute`` makes), with the
  paper's method and with the direct one, for a lock of one joint: c(t), checked;
* ``core.goal_planning.plan_goal``: from the goal to the path, the c(t) of the same lock
  (Gauss-Newton on the jumps over the compiled kernels of ``core.rate_kernel``) and its
  verification (``verification.check_coefficient`` on the sweeps of every lock step, as
  precompute checks it), the first call in the process and the median and best of repeats,
  and once "before": on the batched numpy rate law the package used before its compiled
  kernels became the one implementation (``bench/numpy_rate_law.py``, swapped in);

and prints the mean-jump reduction each gives against c = 0 over every lock step. The tasks:
the 4.3 path (target (9.6, 0, 3) m, T = 12 s, t_a = 2 s, joint_2); another target
((9.0, 1.0, 3.0) m, 12 s); the 4.3 target in 16 s (t_a = 3 s); and, after the 4.3 task ran
with joint_2 locked at 6 s, a second goal ((9.0, 2.0, 4.0) m, 12 s) on the reduced arm, for a
lock of joint_6 (precompute gets the reduced arm as its scenario's arm). The target for a
12 s path is 200 ms. Last, the kernels' compile time (an empty numba cache) and their load
time from the cache, each in a fresh process.

Usage: ``python bench/bench_goal_planning.py [--quick]`` (quick: the same code path on the
4.3 path only, one repeat, no compile measurement).
"""

import argparse
from dataclasses import replace
import os
from pathlib import Path
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from fault_tolerant_planner.core.goal_planning import plan_goal  # noqa: E402
from fault_tolerant_planner.core.rate_kernel import warm_up  # noqa: E402
from fault_tolerant_planner.core.reduced_arm import reduced_arm  # noqa: E402
from fault_tolerant_planner.core.scenario import load_scenario  # noqa: E402
from fault_tolerant_planner.core.trajectory import simulate  # noqa: E402
from fault_tolerant_planner.tools.pipeline import precompute  # noqa: E402
import numpy as np  # noqa: E402
import numpy_rate_law  # noqa: E402

SCENARIO = ROOT / 'config' / 'scenario_4_3.yaml'
TARGET_MS = 200.0
HEADER = ('task', 'T (s)', 'precompute paper', 'precompute direct', 'goal: first',
          'goal: median (best)', 'goal reduction', f'<= {TARGET_MS:.0f} ms?',
          'goal, before (numpy)')


def tasks(quick: bool) -> list[dict]:
    """Return the benchmark tasks: scenario, goal arguments and the joint names."""
    sc = load_scenario(SCENARIO)
    q0 = sc.start_configuration
    base = {'scenario': sc, 'q': q0, 'locked': (), 'joint': 'joint_2', 'target':
            sc.target_position, 'duration': 12.0, 'blend': 2.0}
    rows = [dict(base, name='4.3 path, joint_2')]
    rows.append(dict(base, name='target (9.0, 1.0, 3.0), joint_2',
                     target=np.array([9.0, 1.0, 3.0])))
    if quick:
        return rows
    rows.append(dict(base, name='4.3 target in 16 s, joint_2', duration=16.0, blend=3.0))
    # The 4.3 task with joint_2 locked at 6 s, then a goal from where it ended.
    first = plan_goal(sc.arm, q0, sc.target_position, lock_candidates=1, duration=12.0,
                      blend=2.0)
    run = simulate(sc.arm, first.path, q0, first.c_of_t(first.path.times), locked=(1,),
                   lock_step=120)
    rows.append(dict(base, name='after joint_2 locked: (9.0, 2.0, 4.0), joint_6',
                     q=run.q[-1], locked=(1,), joint='joint_6',
                     target=np.array([9.0, 2.0, 4.0])))
    return rows


def scenario_of(task: dict):
    """Return the scenario precompute gets for a task (the reduced arm if joints are locked)."""
    sc = task['scenario']
    reduced = reduced_arm(sc.arm, task['q'], task['locked'])
    return replace(sc, arm=reduced.arm, start_configuration=reduced.reduce(task['q']),
                   target_position=np.asarray(task['target'], dtype=float),
                   duration=task['duration'], blend_time=task['blend'],
                   lock_joint=task['joint'], lock_time=min(sc.lock_time, task['duration']))


def time_precompute(scenario, method: str) -> tuple[float, str]:
    """Return the wall time of one precompute (s) and its reduction or status."""
    start = time.perf_counter()
    result = precompute(scenario, method=method)
    elapsed = time.perf_counter() - start
    figures = result.verification.get(scenario.lock_joint)
    if result.success and figures:
        return elapsed, f'{figures["reduction"]:.1%}'
    return elapsed, result.status.value


def time_goal(task: dict, repeat: int) -> tuple[float, list[float], object]:
    """Return the first call's time (s), the repeats' times (s) and the last plan."""
    sc = task['scenario']
    k = sc.arm.joint_index(task['joint'])

    def call():
        return plan_goal(sc.arm, task['q'], task['target'], locked=task['locked'],
                         lock_candidates=k, duration=task['duration'], blend=task['blend'],
                         threshold=sc.position_threshold)

    start = time.perf_counter()
    plan = call()
    first = time.perf_counter() - start
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        plan = call()
        times.append(time.perf_counter() - start)
    return first, times or [first], plan


def compile_and_load_times() -> tuple[float, float]:
    """Return warm_up's time with an empty numba cache and then from it, fresh processes."""
    code = ('from fault_tolerant_planner.core.rate_kernel import warm_up; '
            'print(warm_up())')
    figures = []
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(ROOT))
        for _ in range(2):
            out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                                 env=env, check=True)
            figures.append(float(out.stdout.strip().splitlines()[-1]))
    return figures[0], figures[1]


def main() -> int:
    """Run the benchmark and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--quick', action='store_true', help='the 4.3 path only, no repeats')
    args = parser.parse_args()
    repeat = 1 if args.quick else 5
    loaded = warm_up()
    rows, notes = [], []
    for task in tasks(args.quick):
        scenario = scenario_of(task)
        paper = time_precompute(scenario, 'paper')
        direct = time_precompute(scenario, 'direct')
        first, times, plan = time_goal(task, repeat)
        median = statistics.median(times)
        with numpy_rate_law.swapped_in():
            numpy_time = time_goal(task, 0)[0]
        reduction = (f'{plan.expected_reduction:.1%}' if plan.method == 'direct'
                     else f'c = 0 ({plan.reason})' if plan.success else 'rejected')
        rows.append((task['name'], f'{plan.path.duration:.0f}',
                     f'{paper[0]:.3f} s, {paper[1]}', f'{direct[0]:.3f} s, {direct[1]}',
                     f'{first * 1e3:.0f} ms', f'{median * 1e3:.0f} ms ({min(times) * 1e3:.0f})',
                     reduction, 'yes' if median * 1e3 <= TARGET_MS else 'no',
                     f'{numpy_time * 1e3:.0f} ms'))
        stages = ', '.join(f'{name} {value * 1e3:.1f}' for name, value in plan.timings.items()
                           if name != 'total')
        notes.append(f'{task["name"]}: {stages} ms; {plan.fit.steps} Gauss-Newton steps, '
                     f'{plan.fit.evaluations} batches of runs; checks passed: '
                     f'{plan.check is not None and plan.check.ok}')
    widths = [max(len(str(row[i])) for row in rows + [HEADER]) for i in range(len(HEADER))]
    for row in [HEADER] + rows:
        print(' | '.join(str(cell).ljust(width) for cell, width in zip(row, widths)))
    print()
    print('goal stages of the last call:')
    for note in notes:
        print(f'  {note}')
    print(f'kernels loaded from the cache in this process: {loaded:.2f} s (warm_up)')
    if not args.quick:
        compile_s, load_s = compile_and_load_times()
        print(f'kernels, fresh process: compile {compile_s:.2f} s with an empty numba cache, '
              f'{load_s:.2f} s from the cache')
    print(f'load average: {", ".join(f"{x:.2f}" for x in os.getloadavg())} '
          f'({os.cpu_count()} cores)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
