"""
Detect a locked joint from measured and commanded velocities alone, with no fault report.

A joint is *stuck* in a sample when its measured speed is below ``stuck_speed`` while its
commanded speed is above ``command_speed`` (at least twice ``stuck_speed``, so a joint that is
merely slowing through zero is never stuck). A joint stuck for ``ticks`` consecutive samples is
reported locked. With Gaussian measurement noise of standard deviation sigma on a joint that
moves at v > command_speed, one sample is wrongly stuck with probability below
P(|v + n| < stuck_speed) <= Phi((stuck_speed - v) / sigma), and ``ticks`` in a row with that
probability to the power ``ticks``.

A sample is only evidence when the arm was really being driven by the command it is compared
with. A stalled or silent command stream is never evidence: an arm whose commands stopped
holds still (its own command timeout), exactly as a locked joint does. So a sample is
*ignored*, and every run of stuck samples starts again, when

- no command was received within ``command_fresh_s`` before the sample (the stream is stale),
- it falls within ``settle_s`` after the end of such a gap (the arm may still be holding, or
  speeding up again, when the first commands after the gap arrive),
- by their stamps, the command is newer than the joint state (the state cannot show it yet) or
  older than it by more than ``command_fresh_s``.

A lock during a stall is then detected ``settle_s`` plus ``ticks`` samples after the stream
resumes. Times are seconds on one clock (receive times from the node's clock; stamps from the
messages, where both are set).
"""

from dataclasses import dataclass, field

import numpy as np


@dataclass
class LockDetector:
    """
    Consecutive-sample detector for n joints, blind while the command stream stalls.

    :ivar ticks: samples in a row that make a detection.
    :ivar stuck_speed: measured speed below which a joint counts as not moving, rad/s.
    :ivar command_speed: commanded speed above which it should be moving, rad/s.
    :ivar command_fresh_s: longest gap between received commands that still counts as a
        live stream, s (three periods of the 20 Hz planner by default).
    :ivar settle_s: samples are ignored for this long after a gap in the stream ends, s.
    """

    n_joints: int
    ticks: int = 5
    stuck_speed: float = 1e-3
    command_speed: float = 2e-3
    command_fresh_s: float = 0.15
    settle_s: float = 0.1
    counts: np.ndarray = field(init=False)
    ignored: int = field(init=False, default=0)
    """Samples ignored so far because the command stream was stale or out of step."""

    def __post_init__(self) -> None:
        """Check the settings and start with no stuck samples."""
        if self.ticks < 1:
            raise ValueError(f'ticks must be >= 1, got {self.ticks}')
        if not 0 < 2 * self.stuck_speed <= self.command_speed:
            raise ValueError('need 0 < 2 stuck_speed <= command_speed')
        if not (self.command_fresh_s > 0 and self.settle_s >= 0):
            raise ValueError('need command_fresh_s > 0 and settle_s >= 0')
        self.counts = np.zeros(self.n_joints, dtype=int)
        self._commanded: np.ndarray | None = None
        self._command_received_s = -np.inf
        self._command_stamp_s = 0.0
        self._settled_at_s = -np.inf

    def command(self, velocity: np.ndarray, *, received_s: float, stamp_s: float = 0.0) -> None:
        """
        Take a commanded velocity, shape (n,), rad/s, received at ``received_s``.

        :param stamp_s: the command's own stamp, s (0: none).
        """
        if received_s - self._command_received_s > self.command_fresh_s:
            self._settled_at_s = received_s + self.settle_s   # a gap (or the first) ends
        self._commanded = np.asarray(velocity, dtype=float)
        self._command_received_s, self._command_stamp_s = received_s, stamp_s

    def sample_is_evidence(self, received_s: float, stamp_s: float = 0.0) -> bool:
        """Tell whether a joint state received at ``received_s`` (stamp ``stamp_s``) counts."""
        if self._commanded is None or received_s < self._settled_at_s:
            return False
        if received_s - self._command_received_s > self.command_fresh_s:
            return False
        if stamp_s > 0 and self._command_stamp_s > 0:
            lag_s = stamp_s - self._command_stamp_s
            return 0.0 <= lag_s <= self.command_fresh_s
        return True

    def update(self, measured: np.ndarray, *, received_s: float, stamp_s: float = 0.0,
               ignore: set[int] = frozenset()) -> list[int]:
        """
        Feed one joint state's velocities (rad/s, shape (n,)); return newly locked joints.

        :param received_s: when the state was received, s.
        :param stamp_s: its stamp, s (0: none).
        :param ignore: joints already known to be locked.
        """
        if not self.sample_is_evidence(received_s, stamp_s):
            self.ignored += 1
            self.counts[:] = 0
            return []
        stuck = ((np.abs(measured) < self.stuck_speed)
                 & (np.abs(self._commanded) > self.command_speed))
        self.counts = np.where(stuck, self.counts + 1, 0)
        return [int(k) for k in np.flatnonzero(self.counts == self.ticks) if k not in ignore]
