"""
Figures of a recorded closed-loop run for the demo's summary, from the review's analysis.

A thin view of :func:`review_analysis.review_log`: the same topics, switch rule, tick
numbering (``planner/task_time``) and deviation as ``ftplanner review``.
"""

from dataclasses import dataclass

from fault_tolerant_planner.tools.log_reader import DecodedLog, LoggedMessage
from fault_tolerant_planner.tools.review_analysis import rate_figures, review_log, ReviewOptions
import numpy as np


@dataclass(frozen=True)
class RunSummary:
    """
    What a recorded run shows.

    :ivar command_count: joint_commands messages.
    :ivar mean_period_s: mean period of the command stamps, s.
    :ivar p99_period_error_s: 99th percentile of |period - nominal|, s.
    :ivar switch_tick: the planner's tick of the switch command (from planner/task_time,
        else counted from the first recorded command; None: no lock or no switch).
    :ivar jump: command step at the switch, shape (n,), rad/s (None without a switch).
    :ivar locked_joint_zero_after_switch: the locked joint stays at 0 from the switch on.
    :ivar max_deviation: max |actual - desired| end-effector position per axis, shape (3,), m.
    :ivar figures: the review's figures of the same run (see ``review_log``).
    """

    command_count: int
    mean_period_s: float
    p99_period_error_s: float
    switch_tick: int | None
    jump: np.ndarray | None
    locked_joint_zero_after_switch: bool
    max_deviation: np.ndarray
    figures: dict | None = None

    @property
    def jump_norm(self) -> float | None:
        """Norm of the jump, rad/s."""
        return None if self.jump is None else float(np.linalg.norm(self.jump))


def summarize(messages: list[LoggedMessage], joint_names: tuple[str, ...],
              locked_joint: str | None, *, nominal_period_s: float,
              namespace: str = '') -> RunSummary:
    """
    Compute the figures from decoded messages (see :func:`log_reader.read_messages`).

    The lock is the review's first lock that includes ``locked_joint`` (None: no lock
    figures); the p99 period error is taken against ``nominal_period_s``.

    :raises ValueError: fewer than two joint_commands messages.
    """
    review = review_log(DecodedLog(messages),
                        ReviewOptions(namespace=namespace, joints=tuple(joint_names)))
    commands = review.topics.commands
    if commands is None or len(commands.time_ns) < 2:
        raise ValueError('fewer than two joint_commands messages in the log')
    rates = rate_figures(commands.time_ns, nominal_period_s)
    switch, jump, zero_after = None, None, True
    if locked_joint is not None:
        row = next((r for r in review.figures['locks']
                    if locked_joint in r['lock']['locked_joints']), None)
        lock = row['lock'] if row is not None else {}
        switch = lock.get('switch_tick')
        commanded = (row['jump']['commanded'] or {}) if row is not None else {}
        if switch is not None and commanded:
            jump = np.array(commanded['jump_rad_s'], dtype=float)
        zero_after = bool(lock.get('locked_zero_after_switch'))
    deviation = review.figures['deviation']['planner_max_m']
    return RunSummary(
        command_count=rates['count'], mean_period_s=rates['mean_period_s'],
        p99_period_error_s=rates['p99_period_error_s'], switch_tick=switch, jump=jump,
        locked_joint_zero_after_switch=zero_after,
        max_deviation=(np.array(deviation, dtype=float) if deviation is not None
                       else np.full(3, np.nan)),
        figures=review.figures)
