"""
Tick numbers and task time of a log's commands, from what the planner published.

The planner publishes ``planner/task_time`` (``sensor_msgs/TimeReference``) at every tick:
``header.stamp`` is the stamp of that tick's ``joint_commands`` message and ``time_ref`` the
task time t_k = k dt. Commands are matched to it by stamp, so a recording that started late
still numbers its ticks as the planner did. Without it, ticks are numbered from the first
recorded command and times counted from it (the notes say so). Without commands, times are task
times if the log has ``planner/task_time`` on the stamps' clock, else counted from the first
joint state.
"""

from dataclasses import dataclass

from fault_tolerant_planner import topics as package
from fault_tolerant_planner.tools.joint_series import JointSeries
from fault_tolerant_planner.tools.log_reader import LoggedMessage, stamp_ns, time_ns
import numpy as np

FROM_TASK_TIME = package.TASK_TIME.name
FROM_FIRST_COMMAND = 'first recorded command'
FROM_FIRST_STATE = 'first recorded joint state'


@dataclass(frozen=True)
class TaskClock:
    """
    Time origin of the report and the tick of each command.

    :ivar origin_ns: time 0, on the series' time base, int ns: with task times, the median of
        command time - task time over the matched commands (robust to timer jitter and to
        the idle ticks the planner reports at task time 0).
    :ivar source: where ticks and times come from (``FROM_*``).
    :ivar ticks: tick number of each command, -1 where unknown, shape (K,) (None: no commands).
    :ivar task_time_s: task time of each command, s, NaN where unknown (None: no commands).
    :ivar period_s: the planner's tick period from its task times, s (None: not known).
    """

    origin_ns: int
    source: str
    ticks: np.ndarray | None
    task_time_s: np.ndarray | None
    period_s: float | None = None

    def seconds(self, ns: int | None) -> float | None:
        """Time ``ns`` (int ns, the series' base) in s from the origin, None if unknown."""
        return None if ns is None else (ns - self.origin_ns) * 1e-9

    def tick(self, index: int | None) -> int | None:
        """Tick of the command at ``index`` (None: unknown)."""
        if index is None or self.ticks is None or self.ticks[index] < 0:
            return None
        return int(self.ticks[index])

    def command_time_s(self, index: int | None, commands: JointSeries) -> float | None:
        """Task time of the command at ``index``, s (from its time if not published)."""
        if index is None:
            return None
        if self.task_time_s is not None and np.isfinite(self.task_time_s[index]):
            return float(self.task_time_s[index])
        return self.seconds(int(commands.time_ns[index]))


def task_clock(task_times: list[LoggedMessage], commands: JointSeries | None,
               states: JointSeries, notes: list[str], stamped: bool = True) -> TaskClock:
    """
    Build the clock of the report (see the module's rules).

    :param task_times: the ``planner/task_time`` messages (may be empty).
    :param commands: the commands (None: none read).
    :param states: the joint states.
    :param notes: the review's notes; a line is added when the fallback is used.
    :param stamped: the series' time base is header stamps (else log times).
    :return: the clock.
    """
    if commands is None:
        if task_times and stamped:
            offsets = [stamp_ns(m.message) - time_ns(m.message.time_ref) for m in task_times]
            return TaskClock(int(np.median(offsets)), FROM_TASK_TIME, None, None)
        return TaskClock(int(states.time_ns[0]), FROM_FIRST_STATE, None, None)
    by_stamp = {stamp_ns(m.message): time_ns(m.message.time_ref) for m in task_times}
    matched = np.array([by_stamp.get(int(s), -1) if s > 0 else -1 for s in commands.stamps],
                       dtype=np.int64)
    found = matched >= 0
    if not found.any():
        why = ('no ' + FROM_TASK_TIME if not task_times else
               f'no {FROM_TASK_TIME} stamp matches a command stamp')
        notes.append(f'{why} in the log: ticks are numbered and times given from the first '
                     'recorded command')
        return TaskClock(int(commands.time_ns[0]), FROM_FIRST_COMMAND,
                         np.arange(len(commands.time_ns)), None)
    steps = np.diff(np.unique(matched[found]))
    period_ns = int(np.median(steps)) if len(steps) else 0
    ticks = (np.where(found, np.round(matched / period_ns), -1).astype(np.int64)
             if period_ns > 0 else np.where(found, 0, -1))
    origin = int(np.median(commands.time_ns[found] - matched[found]))
    task_time_s = np.where(found, matched / 1e9, np.nan)
    if not found.all():
        notes.append(f'{int((~found).sum())} of {len(found)} commands have no '
                     f'{FROM_TASK_TIME} message: their tick is unknown')
    return TaskClock(origin, FROM_TASK_TIME, ticks, task_time_s,
                     period_ns * 1e-9 if period_ns > 0 else None)
