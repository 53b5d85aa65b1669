"""
``ftplanner review``: the velocity jump at a joint lock, read back from a recorded run.

Usage::

    ftplanner review LOG [--joint-states TOPIC] [--commands TOPIC|none] [--joints J1,J2,...]
                         [--command-interface velocity|position] [--namespace NS]
                         [--arm ARM_YAML] [--plots DIR] [--json] [--compare BASELINE_LOG]

``LOG`` is a rosbag2 folder (its ``*.mcap`` files; ``metadata.yaml`` is not needed), the
demo's output folder (its ``bag/``) or one ``.mcap`` file, ours or anyone's, as long as it
holds a ``sensor_msgs/msg/JointState`` topic of measurements. Which topics are read
(``--joint-states``, default ``joint_states`` or the only other one; ``--commands``, default
``joint_commands`` or the only Float64MultiArray or JointTrajectory topic; the namespace of
the lock message and the planner's topics): see :mod:`.review_topics`. Topic names may be
given with or without the leading ``/``; names without it are resolved in ``--namespace``.
Joints are matched by name; a Float64MultiArray's values are those of ``--joints`` (default
the arm model's joints), velocities unless ``--command-interface position``. A file cut short
(a killed recording) is read up to the cut and reported as truncated.

What is reported (s, rad, rad/s, rad/s^2, m, m/s):

* Locks, one row each: the ``fault/joint_lock`` message, the planner's locked set
  (``planner/locked_joints``) with the lock angle, and the switch (the rules:
  :mod:`.review_locks`). Latencies from the lock message to the locked set and to the switch
  command (log times). Ticks and task times come from ``planner/task_time`` when the log has
  it, else from the first recorded command (:mod:`.task_clock`); header stamps are used when
  they are on the log's clock, log times otherwise (the report says which).
* Velocity jump per joint (eq. 14 on the log) and the acceleration it demands, jump / dt with
  dt the nominal (median) command period: commanded, the switch command minus the one
  before; measured, from the joint states alone (also without commands); the planner's own
  (``planner/velocity_jump``, the norm from ``diagnostics``). Their norms, and the
  end-effector velocity jumps J_P(q) times the joint jumps, m/s.
* Max end-effector position deviation |actual - desired| per axis: from the planner's
  ``planner/actual_position`` and ``planner/desired_position``, and from forward kinematics
  of ``joint_states`` (``--arm``, default the package's ``ssrms_arm.yaml``) against the
  desired points.
* Rates of commands and joint states: mean and median period, p99 |period - median|, max
  period, missed ticks (a period of k medians counts k - 1).
* Joint speed and command acceleration limits of the arm model that were exceeded (the
  command step at the switch is checked on its own line, as an acceleration demand).

``--compare BASELINE_BAG`` prints both runs side by side in the shape of the paper's Table 3:
per joint |jump| and |jump| / dt of the baseline and of this run, and the reduction
1 - |this| / |baseline| (e.g. ``review runs/ck/bag --compare runs/c0/bag``). ``--json``
prints the same figures as one JSON object (``{"run": ..., "baseline": ..., "comparison":
...}`` with ``--compare``; missing figures are null). ``--plots DIR`` writes PNG files:

* ``review_joint_velocities.png`` (cf. Fig. 6): commanded (steps, held to the next
  command) and measured joint velocities, rad/s, over time, s (from the first command), one
  panel per joint, the locked joint's label in red; vertical lines at the lock message
  (dotted), the planner's locked set (dash-dot) and the switch (dashed); with ``--compare``
  the baseline's commands dashed grey and its marks grey.
* ``review_joint_velocities_zoom.png``: the same from 0.25 s before the lock to 0.3 s after
  the switch, every sample marked, so the step of each joint is visible (lock runs only).
* ``review_deviation.png`` (cf. Fig. 7): end-effector deviation actual - desired per axis
  x, y, z, mm, over time, s, from the planner's topics (else forward kinematics); the
  baseline dashed.
* ``review_coefficient.png``: the c_k(t) the planner used (``planner/coefficient``),
  rad^2/(m^3 s), over time, s (written when a run recorded it).
* ``review_jumps.png``: per-joint velocity jumps at the switch, rad/s, as bars, commanded
  and measured, signed (linear) and |jump| (log scale); with ``--compare`` the baseline's
  bars in grey beside this run's (lock runs only).

Bad input (not an MCAP file, a truncated file with nothing readable, no JointState topic,
several candidate topics, an unknown topic name, a Float64MultiArray whose joint order is not
known) gives a one-line error and exit code 2.
"""

import argparse
import json
import math
import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the analysis (numpy, mcap, rclpy) is imported when a review runs
    from fault_tolerant_planner.tools.review_analysis import Review


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``review`` subcommand on the ``ftplanner`` subparsers."""
    parser = subparsers.add_parser(
        'review', help='velocity jump, deviation and rates of a recorded run',
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bag', metavar='LOG',
                        help='rosbag2 folder, demo output folder or .mcap file')
    parser.add_argument('--joint-states', metavar='TOPIC',
                        help='measured sensor_msgs/JointState topic (default joint_states, '
                             'else the only other one)')
    parser.add_argument('--commands', metavar='TOPIC',
                        help='command topic: JointState, Float64MultiArray or JointTrajectory '
                             '(default joint_commands, else the only array or trajectory '
                             'topic; "none": read no commands)')
    parser.add_argument('--joints', metavar='J1,J2,...', type=_joint_list,
                        help='joint order of Float64MultiArray commands and of the report '
                             "(default: the arm model's joints)")
    parser.add_argument('--command-interface', default='velocity', metavar='velocity|position',
                        help='what Float64MultiArray commands carry (default velocity)')
    parser.add_argument('--namespace', metavar='NS',
                        help='namespace of relative topic names (default: that of the joint '
                             'states topic, then its parents)')
    parser.add_argument('--arm', default='ssrms_arm.yaml',
                        help='arm model YAML for kinematics and limits (name in config/ or '
                             'path)')
    parser.add_argument('--plots', metavar='DIR', help='write the PNG figures to DIR')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--compare', metavar='BASELINE_LOG',
                        help='a baseline run (e.g. --c0) to set side by side')
    parser.set_defaults(run=run_review)
    return parser


def _joint_list(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(',') if n.strip())
    if not names or len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(f'{text!r} is not a list of distinct joint names')
    return names


def run_review(args: argparse.Namespace) -> int:
    """Review one run, or a run against a baseline; print the report or JSON."""
    from fault_tolerant_planner.tools.joint_series import INTERFACES
    from fault_tolerant_planner.tools.review_analysis import (
        review_file, ReviewError, ReviewOptions)
    if args.command_interface not in INTERFACES:
        raise ReviewError(f'--command-interface {args.command_interface!r} is not one of '
                          f'{", ".join(INTERFACES)}')
    options = ReviewOptions(joint_states=args.joint_states, commands=args.commands,
                            namespace=args.namespace, arm=args.arm, joints=args.joints,
                            command_interface=args.command_interface)
    this = review_file(args.bag, options)
    baseline = review_file(args.compare, options) if args.compare else None
    if args.plots:
        from fault_tolerant_planner.tools.review_plots import write_review_plots
        for path in write_review_plots(this, args.plots, baseline=baseline):
            print(f'wrote {path}', file=sys.stderr)
    print(json.dumps(review_json(this, baseline), indent=2, allow_nan=False) if args.json
          else review_text(this, baseline))
    return 0


def review_json(this: 'Review', baseline: 'Review | None' = None) -> dict:
    """
    Return the figures as one JSON-ready object (with the comparison against a baseline).

    Numbers that are not finite become None (null).
    """
    from fault_tolerant_planner.tools.review_report import comparison_figures
    if baseline is None:
        return _finite(this.figures)
    return _finite({'run': this.figures, 'baseline': baseline.figures,
                    'comparison': comparison_figures(this.figures, baseline.figures)})


def _finite(tree: object) -> object:
    if isinstance(tree, dict):
        return {key: _finite(value) for key, value in tree.items()}
    if isinstance(tree, (list, tuple)):
        return [_finite(value) for value in tree]
    if isinstance(tree, float) and not math.isfinite(tree):
        return None
    return tree


def review_text(this: 'Review', baseline: 'Review | None' = None) -> str:
    """Return the aligned text report."""
    from fault_tolerant_planner.tools.review_report import format_comparison, format_review
    if baseline is None:
        return format_review(this.figures)
    return format_comparison(this.figures, baseline.figures)
