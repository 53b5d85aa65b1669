"""
Every compensation method on random tasks of both arms, beside c = 0, in one process.

For the SSRMS-type arm (``config/scenario_4_3.yaml``) and the Panda
(``config/scenario_panda.yaml``) it draws seeded tasks: a start configuration near the
scenario's (each joint moved by N(0, 0.25 rad)) and a target at a random direction and
distance from its tip (SSRMS 0.4-1.5 m, Panda 0.1-0.3 m), on the scenario's timing; a task
is kept only if its lock-free run with c = 0 passes every check (eq. 12, the threshold,
the joint limits). On each, ``tools.methods.compare_methods`` evaluates every method for a
lock of one candidate (the joint of the arm's shipped c(t) file: SSRMS joint_2, Panda
panda_joint4) and of any of a set (SSRMS joint_1, 2, 3, 5, 6; Panda joints 1-6), at every
step, and this prints per method: the median and the
lowest reduction of the mean jump and of the worst jump against c = 0 over the tasks where
the method is feasible, the share of tasks where it is feasible (and, for a null-space
search, where it found a policy that beats c = 0), and the median planning time. Before
the random tasks, each arm's shipped task itself, as ``ftplanner methods`` prints it.

Usage: ``python bench/bench_methods.py [--tasks N] [--quick]`` (default 20 tasks per arm;
quick: the same code path on 1 task per arm and 3 candidates for the set).
"""

import argparse
from dataclasses import replace
import os
from pathlib import Path
import sys

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from fault_tolerant_planner.core.kinematics import forward_kinematics  # noqa: E402
from fault_tolerant_planner.core.scenario import load_scenario  # noqa: E402
from fault_tolerant_planner.core.sweep import free_run  # noqa: E402
from fault_tolerant_planner.core.verification import check_run  # noqa: E402
from fault_tolerant_planner.tools.methods import (  # noqa: E402
    best_method, compare_methods, format_methods)
import numpy as np  # noqa: E402

# Per arm: scenario, target distance (m), the joint one fears (that of its shipped c(t)
# file) and the set of joints any of which may lock.
ARMS = (('SSRMS', 'scenario_4_3.yaml', (0.4, 1.5), 'joint_2',
         ('joint_1', 'joint_2', 'joint_3', 'joint_5', 'joint_6')),
        ('Panda', 'scenario_panda.yaml', (0.1, 0.3), 'panda_joint4',
         tuple(f'panda_joint{i}' for i in range(1, 7))))


def random_tasks(scenario, distance: tuple[float, float], count: int, seed: int) -> list:
    """Return ``count`` scenarios of random tasks whose c = 0 run passes every check."""
    rng = np.random.default_rng(seed)
    found, tries = [], 0
    while len(found) < count:
        tries += 1
        if tries > 50 * count:
            raise RuntimeError(f'only {len(found)} feasible tasks in {tries} draws')
        q0 = scenario.start_configuration + rng.normal(0.0, 0.25, scenario.arm.n_joints)
        direction = rng.normal(size=3)
        target = forward_kinematics(scenario.arm, q0) + (
            rng.uniform(*distance) * direction / np.linalg.norm(direction))
        task = replace(scenario, start_configuration=q0, target_position=target)
        path = task.path()
        run = free_run(task.arm, path, q0, np.zeros(path.n_steps + 1))
        held = np.vstack([run.qd[0], np.zeros((1, task.arm.n_joints))])
        if np.isfinite(held).all() and check_run(task.arm, path, held, run.deviation[0],
                                                 task.position_threshold, q0=q0).ok:
            found.append(task)
    return found


def summarise(results: list[list]) -> list[tuple]:
    """Per method (row order of the first task): the figures over the tasks."""
    rows = []
    for index, first in enumerate(results[0]):
        name = first.name.split(':')[0].split(' (c0')[0]
        zero = [task[0] for task in results]
        mine = [task[index] for task in results]
        usable = [(m, z) for m, z in zip(mine, zero) if m.feasible and not m.fallback
                  and np.isfinite(m.mean_jump)]
        if index == 0:
            usable = [(m, z) for m, z in zip(mine, zero)]
        mean = [1 - m.mean_jump / z.mean_jump for m, z in usable]
        worst = [1 - m.worst_jump / z.worst_jump for m, z in usable]
        times = [m.planning_time_s for m in mine]

        def figures(values):
            if not values:
                return 'n/a', 'n/a'
            return f'{np.median(values):.1%}', f'{min(values):.1%}'

        rows.append((name, *figures(mean), *figures(worst),
                     f'{len(usable)}/{len(mine)}', f'{np.median(times):.2f} s'))
    return rows


def main(argv=None) -> int:
    """Run the benchmark and print one table per arm and candidate set."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--tasks', type=int, default=20, help='tasks per arm (default 20)')
    parser.add_argument('--quick', action='store_true', help='1 task per arm, 3 candidates')
    args = parser.parse_args(argv)
    count = 1 if args.quick else args.tasks
    header = ('method', 'mean red. median', 'mean red. lowest', 'worst red. median',
              'worst red. lowest', 'feasible', 'planning')
    for label, name, distance, feared, joints in ARMS:
        scenario = load_scenario(ROOT / 'config' / name)
        tasks = random_tasks(scenario, distance, count, seed=61)
        sets = ((feared,), joints[:3] if args.quick else joints)
        for names in sets:
            candidates = tuple(scenario.arm.joint_index(joint) for joint in names)
            shipped = compare_methods(scenario, candidates)
            print(f'{label}, the shipped task ({name}):')
            print(format_methods(shipped, best_method(shipped, 'mean'), list(names)))
            print()
            results = [compare_methods(task, candidates) for task in tasks]
            table = [header] + summarise(results)
            widths = [max(len(row[i]) for row in table) for i in range(len(header))]
            print(f'{label}, {len(tasks)} random tasks, a lock of any of {", ".join(names)}:')
            for row in table:
                print('  ' + ' | '.join(cell.ljust(w) for cell, w in zip(row, widths)))
            print()
    print('reductions against c = 0 over the tasks where the method is feasible (c0: all); '
          'feasible: every check passes, or breaks only what c = 0 breaks, no more')
    print(f'load average: {", ".join(f"{x:.2f}" for x in os.getloadavg())} '
          f'({os.cpu_count()} cores)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
