"""Detect a locked joint from measured and commanded velocities alone, with no fault report.

A joint is *stuck* in a sample when its measured speed is below ``stuck_speed`` while its
commanded speed is above ``command_speed`` (at least twice ``stuck_speed``, so a joint that is
merely slowing through zero is never stuck). A joint stuck for ``ticks`` consecutive samples is
reported locked. With Gaussian measurement noise of standard deviation sigma on a joint that
moves at v > command_speed, one sample is wrongly stuck with probability below
P(|v + n| < stuck_speed) <= Phi((stuck_speed - v) / sigma), and ``ticks`` in a row with that
probability to the power ``ticks``.
"""

from dataclasses import dataclass, field

import numpy as np


@dataclass
class LockDetector:
    """Consecutive-sample detector for n joints.

    :ivar ticks: samples in a row that make a detection.
    :ivar stuck_speed: measured speed below which a joint counts as not moving, rad/s.
    :ivar command_speed: commanded speed above which it should be moving, rad/s.
    """

    n_joints: int
    ticks: int = 5
    stuck_speed: float = 1e-3
    command_speed: float = 2e-3
    counts: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        """Check the settings and start with no stuck samples."""
        if self.ticks < 1:
            raise ValueError(f'ticks must be >= 1, got {self.ticks}')
        if not 0 < 2 * self.stuck_speed <= self.command_speed:
            raise ValueError('need 0 < 2 stuck_speed <= command_speed')
        self.counts = np.zeros(self.n_joints, dtype=int)

    def update(self, measured: np.ndarray, commanded: np.ndarray,
               ignore: set[int] = frozenset()) -> list[int]:
        """Feed one sample (rad/s, shape (n,)); return joints that just reached ``ticks``.

        :param ignore: joints already known to be locked.
        """
        stuck = (np.abs(measured) < self.stuck_speed) & (np.abs(commanded) > self.command_speed)
        self.counts = np.where(stuck, self.counts + 1, 0)
        return [int(k) for k in np.flatnonzero(self.counts == self.ticks) if k not in ignore]
