"""ftplanner: offline planning, reproduction of the paper, closed-loop runs and their review.

Subcommands: ``precompute`` (make c_k(t) and write the file the planner node loads),
``reproduce`` (the paper's Sections 4.2-4.4 side by side with its values), ``report`` (the
extensions beyond the paper), ``simulate`` (one run as CSV), ``demo`` (the ROS nodes in closed
loop with a lock, recorded to MCAP) and ``review`` (a recording read back). Units: s, rad,
rad/s, m; c in rad^2/(m^3 s).
"""

import argparse
import csv
from dataclasses import replace
import json
from pathlib import Path
import sys

import numpy as np

from fault_tolerant_planner.core.coefficient_file import (
    coefficient_file_data, load_coefficient_file, write_coefficient_file)
from fault_tolerant_planner.core.errors import PlannerError
from fault_tolerant_planner.core.scenario import load_scenario
from fault_tolerant_planner.core.trajectory import simulate
from fault_tolerant_planner.paths import config_file

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    """Argument parser whose errors are one line and exit code 2."""

    def error(self, message: str) -> None:
        """Print a one-line error and exit with code 2."""
        sys.stderr.write(f'{self.prog}: error: {message}\n')
        raise SystemExit(EXIT_USAGE)


def _progress_bar(stage: str, fraction: float) -> None:
    width = 30
    filled = int(round(width * fraction))
    sys.stderr.write(f'\r[{"#" * filled}{"." * (width - filled)}] {fraction:4.0%} {stage:<24}')
    if fraction >= 1.0:
        sys.stderr.write('\n')
    sys.stderr.flush()


def run_precompute(args: argparse.Namespace) -> int:
    """Make c_k(t) (paper: samples then fit; direct: optimised); write the c_k(t) file."""
    from fault_tolerant_planner.core.coefficient_file import ANY_JOINT, direct_file_data
    from fault_tolerant_planner.tools.pipeline import direct_lock, recoverable_joints
    scenario = load_scenario(config_file(args.scenario))
    joint = args.joint or scenario.lock_joint
    if joint == ANY_JOINT and args.method == 'paper':
        raise PlannerError('--joint any needs --method direct (the paper fits one joint)')
    if joint != ANY_JOINT:
        scenario = replace(scenario, lock_joint=scenario.arm.joint_names[
            scenario.arm.joint_index(joint)])
    if args.method == 'direct':
        names = scenario.arm.joint_names
        if joint == ANY_JOINT:
            joints, left_out = recoverable_joints(scenario)
        else:
            joints, left_out = [scenario.lock_index], []
        weights = _weights(args.weights, [names[k] for k in joints])
        fit = direct_lock(scenario, joints, weights=weights, degree=args.degree,
                          objective=args.objective)
        verification = {names[k]: _verification(fit.uncompensated[k], fit.sweeps[k])
                        for k in joints}
        data = direct_file_data(scenario, fit, locked_joint=joint,
                                joints=[names[k] for k in joints], verification=verification)
        if left_out:
            data['joints_left_out'] = [names[k] for k in left_out]
        summary = ', '.join(f'{name} {v["reduction"]:.1%}' for name, v in verification.items())
    else:
        from fault_tolerant_planner.tools.pipeline import unknown_lock
        unknown = unknown_lock(scenario, progress=_progress_bar if not args.quiet else
                               (lambda stage, fraction: None))
        verification = _verification(unknown.sweep_before, unknown.sweep_after)
        data = coefficient_file_data(scenario, unknown.samples, unknown.fit,
                                     verification=verification)
        summary = (f'order {unknown.fit.order}, segments '
                   f'{unknown.fit.function.segments[0]:.2f}-'
                   f'{unknown.fit.function.segments[1]:.2f} s, average jump '
                   f'{verification["avg_jump_before"]:.4e} -> '
                   f'{verification["avg_jump_after"]:.4e} rad/s '
                   f'({verification["reduction"]:.1%} less)')
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    write_coefficient_file(args.out, data)
    print(f'c_k(t) ({args.method}) for {joint} written to {args.out}: {summary}')
    return 0


def _verification(before, after) -> dict:
    """Average and max jump of two sweeps (c = 0 and with c(t)), rad/s."""
    return {'avg_jump_before': before.average_jump, 'avg_jump_after': after.average_jump,
            'reduction': 1.0 - after.average_jump / before.average_jump,
            'max_jump_after': float(after.jump_norm.max()),
            'healthy_max_step_change': after.healthy_max_step}


def _weights(text: str | None, names: list[str]):
    """``joint_1=2,joint_2=1`` as weights in the order of ``names`` (None: default)."""
    if not text:
        return None
    given = {}
    for item in text.split(','):
        name, _, value = item.partition('=')
        if name.strip() not in names:
            raise PlannerError(f'--weights: {name.strip()!r} is not one of {names}')
        try:
            given[name.strip()] = float(value)
        except ValueError:
            raise PlannerError(f'--weights: {item!r} is not name=number') from None
    return np.array([given.get(name, 0.0) for name in names])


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
    figures = beyond_the_paper(load_scenario(config_file(args.scenario)))
    print(json.dumps(figures, indent=2) if args.json else format_report(figures))
    return 0


def run_simulate(args: argparse.Namespace) -> int:
    """One run exported as CSV."""
    scenario = load_scenario(config_file(args.scenario))
    path = scenario.path()
    if args.ck is not None:
        joint = args.lock or scenario.lock_joint
        c = load_coefficient_file(args.ck, scenario=scenario,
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
    if args.feedback_gain or args.switch_delay:
        from fault_tolerant_planner.core.delayed_lock import simulate_loop
        if args.switch_delay and lock_step is None:
            raise PlannerError('--switch-delay needs --lock and --at')
        c_table = np.broadcast_to(np.asarray(c, dtype=float), path.times.shape)
        run = simulate_loop(scenario.arm, path, scenario.start_configuration, c_table,
                            locked=locked, lock_step=lock_step,
                            delay_steps=args.switch_delay, gain=args.feedback_gain)
    else:
        run = simulate(scenario.arm, path, scenario.start_configuration, c, locked=locked,
                       lock_step=lock_step)
    write_trajectory_csv(args.csv, run)
    summary = f'wrote {len(run.times)} rows to {args.csv}'
    if lock_step is not None:
        summary += f'; jump at the lock {np.linalg.norm(run.jump):.4e} rad/s'
    print(summary + f'; max deviation {run.max_deviation.max() * 1e3:.2f} mm')
    return 0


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
    """The closed loop with a lock, recorded to MCAP."""
    from datetime import datetime, timezone

    from fault_tolerant_planner.tools.demo import DemoOptions, format_summary, run_demo
    if args.lock is not None and args.at is None:
        raise PlannerError('--lock needs --at T (s)')
    out = Path(args.out) if args.out else Path('runs') / (
        'demo_' + datetime.now(timezone.utc).strftime('%Y%m%dT%H%M%SZ')
        + ('_c0' if args.c0 else ''))
    result = run_demo(DemoOptions(scenario=args.scenario, lock=args.lock, at=args.at or 0.0,
                                  c0=args.c0, out=out, unreported=args.unreported,
                                  feedback_gain=args.feedback_gain,
                                  coefficient_file=Path(args.ck) if args.ck else None))
    (out / 'summary.json').write_text(json.dumps(result, indent=2))
    print(json.dumps(result, indent=2) if args.json else format_summary(result))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``ftplanner`` argument parser."""
    parser = _Parser(prog='ftplanner', description=__doc__,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest='command', required=True, parser_class=_Parser)
    pre = sub.add_parser('precompute', help='sample and fit c_k(t), write the c_k(t) file')
    pre.add_argument('--scenario', default='scenario_4_3.yaml',
                     help='scenario YAML (a name in config/ or a path)')
    pre.add_argument('--joint', help="locked joint (default: the scenario's lock.joint), "
                     'or "any" for a lock of an unknown joint (direct method)')
    pre.add_argument('--method', choices=('paper', 'direct'), default='paper',
                     help='paper: sample optimal constants and fit (Section 3.3); direct: '
                     'optimise c(t) for the mean jump over every lock time')
    pre.add_argument('--degree', type=int, default=6, help='Bernstein degree (direct)')
    pre.add_argument('--objective', choices=('mean', 'max'), default='mean',
                     help='direct: minimise the mean or the worst (weighted) jump')
    pre.add_argument('--weights', help='joint weights for --joint any, e.g. joint_1=1,'
                     "joint_2=2 (default: 1 / each joint's uncompensated mean jump)")
    pre.add_argument('--out', required=True, help='c_k(t) YAML file to write')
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
    group.add_argument('--ck', help='c_k(t) file from precompute')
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
    demo.add_argument('--ck', help='c_k(t) file (default: precomputed into the output)')
    demo.add_argument('--out', help='output folder (default runs/demo_<UTC time>)')
    demo.add_argument('--feedback-gain', type=float, metavar='K',
                      help='task-space feedback gain, 1/s (default 5; 0: open loop)')
    demo.add_argument('--unreported', action='store_true',
                      help='inject the lock into the arm only; the monitor must detect it')
    demo.add_argument('--json', action='store_true', help='print the summary as JSON')
    demo.set_defaults(run=run_demo)
    from fault_tolerant_planner.tools.review import add_parser as add_review_parser
    add_review_parser(sub)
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
    except (PlannerError, OSError, ValueError, RuntimeError) as exc:
        print(f'ftplanner {args.command}: error: {exc}', file=sys.stderr)
        return EXIT_USAGE


if __name__ == '__main__':
    sys.exit(main())
