"""
ftplanner: offline planning, reproduction of the paper, closed-loop runs and their review.

Subcommands: ``precompute`` (make c(t) and write the c(t) file the planner node loads),
``reproduce`` (the paper's Sections 4.2-4.4 side by side with its values), ``report`` (the
extensions beyond the paper), ``methods`` (every compensation method on a scenario, for a lock
of any candidate joint), ``simulate`` (one run as CSV), ``demo`` (the ROS nodes in closed
loop with a lock, recorded to MCAP) and ``review`` (a recording read back). Units: s, rad,
rad/s, m; c in rad^2/(m^3 s).

Exit codes: 0 done; 2 a bad argument or file; 3 infeasible (no c(t) passes the checks of
``precompute``, or a scenario no c(t) can fix); 4 no gain (the c(t) does not beat c = 0);
5 the direct method did not converge; 6 a node of a ``demo`` run exited with an error (the
summary is still written). Each failure is one line on stderr.
"""

import argparse
import csv
import json
from pathlib import Path
import sys

from fault_tolerant_planner.core.errors import InfeasibleScenarioError, PlannerError
from fault_tolerant_planner.core.methods import FILE_METHODS, Method, Objective
from fault_tolerant_planner.exit_codes import (
    EXIT_CONFIG, EXIT_INFEASIBLE, EXIT_NO_GAIN, EXIT_NOT_CONVERGED)
from fault_tolerant_planner.paths import config_file

# numpy, scipy and the core are imported in the commands that need them, so that
# ``ftplanner --help`` and the parser stay light (core.methods imports only enum).


class _Parser(argparse.ArgumentParser):
    """Argument parser whose errors are one line and exit code 2."""

    def error(self, message: str) -> None:
        """Print a one-line error and exit with code 2."""
        sys.stderr.write(f'{self.prog}: error: {message}\n')
        raise SystemExit(EXIT_CONFIG)


def _progress_bar(stage: str, fraction: float) -> None:
    width = 30
    filled = int(round(width * fraction))
    sys.stderr.write(f'\r[{"#" * filled}{"." * (width - filled)}] {fraction:4.0%} {stage:<24}')
    if fraction >= 1.0:
        sys.stderr.write('\n')
    sys.stderr.flush()


def _load_scenario(name: str):
    from fault_tolerant_planner.core.scenario import load_scenario
    return load_scenario(config_file(name))


def run_precompute(args: argparse.Namespace) -> int:
    """Make c(t) with :func:`pipeline.precompute`; print one line; exit code by outcome."""
    from fault_tolerant_planner.tools.pipeline import precompute, Status
    result = precompute(_load_scenario(args.scenario), joint=args.joint, method=args.method,
                        degree=args.degree, objective=args.objective,
                        weights=_weights(args.weights), out=args.out,
                        allow_no_gain=args.allow_no_gain,
                        progress=(lambda stage, fraction: None) if args.quiet
                        else _progress_bar)
    joint = result.joint
    if result.written is not None:
        marked = ' (no gain: written for study only)' if result.status is Status.NO_GAIN else ''
        print(f'c(t) ({result.method}) for {joint} written to {result.written}{marked}: '
              f'{result.summary}')
    if result.status is Status.OK:
        return 0
    print(f'ftplanner precompute: {result.status.value}: {result.reason}'
          + ('' if result.written else '; nothing written'), file=sys.stderr)
    return {Status.INFEASIBLE: EXIT_INFEASIBLE, Status.NO_GAIN: EXIT_NO_GAIN,
            Status.NOT_CONVERGED: EXIT_NOT_CONVERGED}[result.status]


def _weights(text: str | None) -> dict[str, float] | None:
    """``joint_1=2,joint_2=1`` as {name: weight} (None: the default weights)."""
    if not text:
        return None
    given = {}
    for item in text.split(','):
        name, _, value = item.partition('=')
        try:
            given[name.strip()] = float(value)
        except ValueError:
            raise PlannerError(f'--weights: {item!r} is not name=number') from None
    return given


def run_reproduce(args: argparse.Namespace) -> int:
    """Run Sections 4.2-4.4 and print the report or JSON."""
    from fault_tolerant_planner.tools.reproduce import format_report, reproduce
    figures, raw = reproduce()
    if args.plots:
        from fault_tolerant_planner.tools.plots import write_reproduction_plots
        for path in write_reproduction_plots(raw, args.plots):
            print(f'wrote {path}', file=sys.stderr)
    if args.json:
        print(json.dumps(figures, indent=2))
    else:
        print(format_report(figures))
    return 0


def run_report(args: argparse.Namespace) -> int:
    """Beyond the paper: direct c(t), every joint, detection delay, feedback."""
    from fault_tolerant_planner.tools.report import beyond_the_paper, format_report
    figures = beyond_the_paper(_load_scenario(args.scenario))
    print(json.dumps(figures, indent=2) if args.json else format_report(figures))
    return 0


def run_simulate(args: argparse.Namespace) -> int:
    """One run exported as CSV; its checks beside it (``<csv>.checks.json``) and on stderr."""
    import numpy as np

    from fault_tolerant_planner.core.coefficient_file import load_coefficient_file
    from fault_tolerant_planner.core.verification import check_run
    from fault_tolerant_planner.core.trajectory import simulate
    scenario = _load_scenario(args.scenario)
    path = scenario.path()
    if args.coefficient_file is not None:
        joint = args.lock or scenario.lock_joint
        c = load_coefficient_file(args.coefficient_file, scenario=scenario,
                                  locked_joint=joint).function(path.times)
    else:
        c = args.c
    locked, lock_step = (), None
    if args.lock is not None:
        if args.at is None:
            raise PlannerError('--lock needs --at T (s)')
        locked = (scenario.arm.joint_index(args.lock),)
        lock_step = int(round(args.at / path.dt))
        if not 0 <= lock_step <= path.n_steps:
            raise PlannerError(f'--at {args.at} s is outside the task 0..{path.duration} s')
    switch_step = lock_step
    if args.feedback_gain or args.switch_delay:
        from fault_tolerant_planner.core.delayed_lock import simulate_loop
        if args.switch_delay and lock_step is None:
            raise PlannerError('--switch-delay needs --lock and --at')
        c_table = np.broadcast_to(np.asarray(c, dtype=float), path.times.shape)
        run = simulate_loop(scenario.arm, path, scenario.start_configuration, c_table,
                            locked=locked, lock_step=lock_step,
                            delay_steps=args.switch_delay, gain=args.feedback_gain)
        switch_step = run.switch_step
    else:
        run = simulate(scenario.arm, path, scenario.start_configuration, c, locked=locked,
                       lock_step=lock_step)
    label = ('lock-free run' if lock_step is None else
             f'{args.lock} locked at t_f = {lock_step * path.dt:.2f} s')
    check = check_run(scenario.arm, path, run.qd, run.deviation, scenario.position_threshold,
                      lock_step=switch_step, run=label, q0=scenario.start_configuration)
    write_trajectory_csv(args.csv, run)
    checks_file = Path(args.csv).with_suffix('.checks.json')
    checks_file.write_text(json.dumps(_checks_json(check), indent=2) + '\n', encoding='utf-8')
    summary = f'wrote {len(run.times)} rows to {args.csv}'
    if lock_step is not None:
        summary += f'; jump at the lock {np.linalg.norm(run.jump):.4e} rad/s'
    print(summary + f'; max deviation {np.abs(run.deviation).max() * 1e3:.2f} mm')
    for violation in check.violations:
        print(f'ftplanner simulate: warning: {violation.message}', file=sys.stderr)
    return 0


def _checks_json(check) -> dict:
    """Return the checks of a simulated run as the JSON side file holds them."""
    return {'within_limits_and_threshold': check.ok,
            'violations': [{'check': v.check, 'run': v.run, 'subject': v.subject,
                            'time_s': v.time, 'value': v.value, 'limit': v.limit,
                            'unit': v.unit, 'message': v.message} for v in check.violations]}


def write_trajectory_csv(path: str | Path, run) -> None:
    """CSV with columns t, q_1..q_n, qd_1..qd_n, x, y, z (s, rad, rad/s, m)."""
    n = run.q.shape[1]
    with open(path, 'w', newline='', encoding='utf-8') as stream:
        writer = csv.writer(stream)
        writer.writerow(['t'] + [f'q_{i + 1}' for i in range(n)]
                        + [f'qd_{i + 1}' for i in range(n)] + ['x', 'y', 'z'])
        for s, t in enumerate(run.times):
            writer.writerow([f'{t:.6f}'] + [f'{v:.12g}' for v in run.q[s]]
                            + [f'{v:.12g}' for v in run.qd[s]]
                            + [f'{v:.12g}' for v in run.position[s]])


def run_demo(args: argparse.Namespace) -> int:
    """Run the closed loop with a lock, recorded to MCAP."""
    from datetime import datetime, timezone

    if args.tasks is not None:
        from fault_tolerant_planner.tools import task_demo
        return task_demo.main(['--tasks', args.tasks] + (['--out', args.out] if args.out else [])
                              + (['--json'] if args.json else []))
    from fault_tolerant_planner.tools.demo import (
        DemoOptions, finish_run, format_summary, run_demo)
    if args.lock is not None and args.at is None:
        raise PlannerError('--lock needs --at T (s)')
    out = Path(args.out) if args.out else Path('runs') / (
        'demo_' + datetime.now(timezone.utc).strftime('%Y%m%dT%H%M%SZ')
        + ('_c0' if args.c0 else ''))
    result = run_demo(DemoOptions(scenario=args.scenario, lock=args.lock, at=args.at or 0.0,
                                  c0=args.c0, out=out, unreported=args.unreported,
                                  feedback_gain=args.feedback_gain,
                                  coefficient_file=(Path(args.coefficient_file)
                                                    if args.coefficient_file else None)))
    return finish_run(result, out, json.dumps(result, indent=2) if args.json
                      else format_summary(result))


def build_parser() -> argparse.ArgumentParser:
    """Return the ``ftplanner`` argument parser."""
    parser = _Parser(prog='ftplanner', description=__doc__,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest='command', required=True, parser_class=_Parser)
    pre = sub.add_parser('precompute', help='make c(t) for a lock, write the c(t) file')
    pre.add_argument('--scenario', default='scenario_4_3.yaml',
                     help='scenario YAML (a name in config/ or a path)')
    pre.add_argument('--joint', help="locked joint (default: the scenario's lock.joint), "
                     'or "any" for a lock of an unknown joint (direct method)')
    pre.add_argument('--method', choices=[m.value for m in FILE_METHODS],
                     default=Method.PAPER.value,
                     help='paper: sample optimal constants and fit (Section 3.3); direct: '
                     'optimise c(t) for the mean jump over every lock time')
    pre.add_argument('--degree', type=int, default=6, help='Bernstein degree (direct)')
    pre.add_argument('--objective', choices=[o.value for o in Objective],
                     default=Objective.MEAN.value,
                     help='direct: minimise the mean or the worst (weighted) jump')
    pre.add_argument('--weights', help='joint weights for --joint any, e.g. joint_1=1,'
                     "joint_2=2 (default: 1 / each joint's uncompensated mean jump)")
    pre.add_argument('--out', required=True, help='c(t) file (YAML) to write')
    pre.add_argument('--allow-no-gain', action='store_true',
                     help='write a c(t) that passes the checks but does not beat c = 0, '
                     'marked no_gain in the file (for study; exit code 4 all the same)')
    pre.add_argument('--quiet', action='store_true', help='no progress bar')
    pre.set_defaults(run=run_precompute)
    rep = sub.add_parser('reproduce', help="the paper's Sections 4.2-4.4")
    rep.add_argument('--json', action='store_true', help='print one JSON object')
    rep.add_argument('--plots', metavar='DIR', help='write Figures 5-9 as PNG files')
    rep.set_defaults(run=run_reproduce)
    rep2 = sub.add_parser('report', help='beyond the paper: direct c(t), every joint, '
                          'detection delay, feedback')
    rep2.add_argument('--scenario', default='scenario_4_3.yaml')
    rep2.add_argument('--json', action='store_true', help='print one JSON object')
    rep2.set_defaults(run=run_report)
    sim = sub.add_parser('simulate', help='one run as CSV')
    sim.add_argument('--scenario', default='scenario_4_3.yaml')
    group = sim.add_mutually_exclusive_group()
    group.add_argument('--c', type=float, default=0.0, help='constant c, rad^2/(m^3 s)')
    group.add_argument('--coefficient-file', '--ck', metavar='FILE',
                       help='c(t) file from precompute (--ck: the same)')
    sim.add_argument('--lock', metavar='JOINT', help='joint that locks')
    sim.add_argument('--at', type=float, metavar='T', help='lock time, s')
    sim.add_argument('--feedback-gain', type=float, default=0.0, metavar='K',
                     help='task-space feedback gain, 1/s (default 0: open loop as the paper)')
    sim.add_argument('--switch-delay', type=int, default=0, metavar='D',
                     help="control intervals between the lock and the planner's switch")
    sim.add_argument('--csv', required=True, help='CSV file to write')
    sim.set_defaults(run=run_simulate)
    demo = sub.add_parser('demo', help='closed-loop run of the ROS nodes with a lock, '
                          'recorded to MCAP')
    demo.add_argument('--scenario', default='scenario_4_3.yaml')
    demo.add_argument('--lock', metavar='JOINT', help='joint to lock (default: none)')
    demo.add_argument('--at', type=float, metavar='T', help='task time of the lock, s')
    demo.add_argument('--c0', action='store_true', help='no compensation (c = 0)')
    demo.add_argument('--coefficient-file', '--ck', metavar='FILE',
                      help='c(t) file (default: precomputed into the output; --ck: the same)')
    demo.add_argument('--out', help='output folder (default runs/demo_<UTC time>)')
    demo.add_argument('--feedback-gain', type=float, metavar='K',
                      help='task-space feedback gain, 1/s (default 5; 0: open loop)')
    demo.add_argument('--unreported', action='store_true',
                      help='inject the lock into the arm only; the monitor must detect it')
    demo.add_argument('--tasks', metavar='FILE',
                      help='run a sequence of goals, paths and locks from a YAML file '
                           '(config/tasks_two_locks.yaml) instead of one task')
    demo.add_argument('--json', action='store_true', help='print the summary as JSON')
    demo.set_defaults(run=run_demo)
    from fault_tolerant_planner.tools.review import add_parser as add_review_parser
    add_review_parser(sub)
    from fault_tolerant_planner.tools.arm_command import add_parser as add_arm_parser
    add_arm_parser(sub)
    from fault_tolerant_planner.tools.methods_command import add_parser as add_methods_parser
    add_methods_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:          # usage errors (code 2) and --help (code 0)
        return int(exc.code or 0)
    try:
        return args.run(args)
    except InfeasibleScenarioError as exc:
        print(f'ftplanner {args.command}: infeasible: {exc}', file=sys.stderr)
        return EXIT_INFEASIBLE
    except (PlannerError, OSError, ValueError, RuntimeError) as exc:
        print(f'ftplanner {args.command}: error: {exc}', file=sys.stderr)
        return EXIT_CONFIG


if __name__ == '__main__':
    sys.exit(main())
