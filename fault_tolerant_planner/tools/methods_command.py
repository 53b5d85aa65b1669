"""
``ftplanner methods --scenario S --joints J1[,J2,...] [--objective mean|worst] [--json]``.

Every compensation method on the scenario's path for an unexpected lock of any of the joints
at every step, one row each (:mod:`tools.methods`); ``best`` is the feasible method with the
lowest mean or worst jump. ``--json``: ``{"methods": [...], "best": NAME, "objective": ...,
"joints": [...]}``. Exit 0, or 2 for a bad argument.
"""

import argparse
import json

from fault_tolerant_planner.core.errors import PlannerError


def run(args: argparse.Namespace) -> int:
    """Compare the methods and print the table or JSON."""
    from fault_tolerant_planner.core.scenario import load_scenario
    from fault_tolerant_planner.paths import config_file
    from fault_tolerant_planner.tools.methods import (
        best_method, compare_methods, format_methods, row_json)
    scenario = load_scenario(config_file(args.scenario))
    arm = scenario.arm
    names = [name.strip() for name in (args.joints or scenario.lock_joint).split(',')]
    if 'all' in names:
        names = list(arm.joint_names)
    candidates = tuple(arm.joint_index(name) for name in names)
    if len(set(candidates)) != len(candidates):
        raise PlannerError(f'--joints names a joint twice: {args.joints}')
    weights = None
    if args.weights:
        weights = [float(value) for value in args.weights.split(',')]
        if len(weights) != len(candidates):
            raise PlannerError(f'--weights needs one number per joint ({len(candidates)})')
    rows = compare_methods(scenario, candidates, weights=weights)
    best = best_method(rows, args.objective)
    names = [arm.joint_names[k] for k in candidates]
    if args.json:
        print(json.dumps({'scenario': scenario.name, 'joints': names,
                          'objective': args.objective,
                          'methods': [row_json(row, rows[0]) for row in rows],
                          'best': best.name}, indent=2))
    else:
        print(format_methods(rows, best, names))
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``methods`` subcommand on the ``ftplanner`` subparsers."""
    parser = subparsers.add_parser(
        'methods', help='every compensation method on a scenario, for a lock of any of the '
        'joints', description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--scenario', default='scenario_4_3.yaml')
    parser.add_argument('--joints', metavar='J1[,J2,...]',
                        help="candidate joints, or 'all' (default: the scenario's lock joint)")
    parser.add_argument('--weights', metavar='W1[,W2,...]',
                        help='weight per candidate joint, how likely its lock is (default '
                        'equal)')
    parser.add_argument('--objective', choices=('mean', 'worst'), default='mean',
                        help='what "best" minimises (default mean)')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.set_defaults(run=run)
    return parser
