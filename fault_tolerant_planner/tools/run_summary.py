"""Figures of a recorded closed-loop run: command rate, jump at the switch, deviation."""

from dataclasses import dataclass

import numpy as np

from fault_tolerant_planner.tools.log_reader import LoggedMessage


@dataclass(frozen=True)
class RunSummary:
    """What a recorded run shows.

    :ivar command_count: joint_commands messages.
    :ivar mean_period_s: mean period of the command stamps, s.
    :ivar p99_period_error_s: 99th percentile of |period - nominal|, s.
    :ivar switch_tick: index of the first command with the locked joint at 0 (None: no lock).
    :ivar jump: command step at the switch, shape (n,), rad/s (None without a lock).
    :ivar locked_joint_zero_after_switch: the locked joint stays at 0 from the switch on.
    :ivar max_deviation: max |actual - desired| end-effector position per axis, shape (3,), m.
    """

    command_count: int
    mean_period_s: float
    p99_period_error_s: float
    switch_tick: int | None
    jump: np.ndarray | None
    locked_joint_zero_after_switch: bool
    max_deviation: np.ndarray

    @property
    def jump_norm(self) -> float | None:
        """Norm of the jump, rad/s."""
        return None if self.jump is None else float(np.linalg.norm(self.jump))


def _stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def summarize(messages: list[LoggedMessage], joint_names: tuple[str, ...],
              locked_joint: str | None, *, nominal_period_s: float,
              namespace: str = '') -> RunSummary:
    """Compute the figures from decoded messages (see :func:`log_reader.read_messages`)."""
    def topic(name):
        return f'{namespace}/{name}'
    commands = [m.message for m in messages if m.topic == topic('joint_commands')]
    if len(commands) < 2:
        raise ValueError('fewer than two joint_commands messages in the log')
    velocity = np.array([[dict(zip(c.name, c.velocity))[j] for j in joint_names]
                         for c in commands])
    stamps = np.array([_stamp_s(c) for c in commands])
    periods = np.diff(stamps)
    switch, jump, zero_after = None, None, True
    if locked_joint is not None:
        k = joint_names.index(locked_joint)
        moving = np.flatnonzero(velocity[:, k] != 0.0)
        if moving.size and moving[-1] + 1 < len(velocity):
            switch = int(moving[-1] + 1)
            jump = velocity[switch] - velocity[switch - 1]
        zero_after = switch is not None and bool(np.all(velocity[switch:, k] == 0.0))
    desired = [m.message for m in messages if m.topic == topic('planner/desired_position')]
    actual = [m.message for m in messages if m.topic == topic('planner/actual_position')]
    deviation = position_deviation(desired, actual)
    return RunSummary(
        command_count=len(commands), mean_period_s=float(periods.mean()),
        p99_period_error_s=float(np.percentile(np.abs(periods - nominal_period_s), 99)),
        switch_tick=switch, jump=jump, locked_joint_zero_after_switch=zero_after,
        max_deviation=np.abs(deviation).max(axis=0) if len(deviation) else np.full(3, np.nan))


def position_deviation(desired: list, actual: list) -> np.ndarray:
    """Actual - desired end-effector position at the actual points' stamps, (K, 3), m.

    The planner stamps the desired point with its tick time and the actual point with the time
    of the joint state it measured, so the desired path is interpolated at the actual stamps;
    actual points outside the desired points' time span are left out.
    """
    if len(desired) < 2 or not actual:
        return np.zeros((0, 3))
    t_desired = np.array([_stamp_s(m) for m in desired])
    p_desired = np.array([[m.point.x, m.point.y, m.point.z] for m in desired])
    t_actual = np.array([_stamp_s(m) for m in actual])
    p_actual = np.array([[m.point.x, m.point.y, m.point.z] for m in actual])
    order = np.argsort(t_desired)
    t_desired, p_desired = t_desired[order], p_desired[order]
    inside = (t_actual >= t_desired[0]) & (t_actual <= t_desired[-1])
    interpolated = np.stack([np.interp(t_actual[inside], t_desired, p_desired[:, k])
                             for k in range(3)], axis=1)
    return p_actual[inside] - interpolated
