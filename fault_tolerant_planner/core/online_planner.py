"""The planner's tick: the compensated resolved-rate command from a measured configuration.

Task time advances by one period per tick (t_k = k * period, k = 0, 1, ...), so the command
sequence is that of eq. (18)/(29) evaluated at the *measured* q. A change of the locked set is
applied from the next tick on (reduced Jacobian, locked joints commanded 0); the step of the
command at that tick is the velocity jump of eq. (14) as the planner sees it. After the task
time T the planner holds zero velocity.
"""

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.joint_lock import healthy_mask
from fault_tolerant_planner.core.path import TaskPath
from fault_tolerant_planner.core.resolved_rate import rate_terms

TRACKING, REDUCED, FINISHED, SINGULAR = 'tracking', 'reduced', 'finished', 'singular'


@dataclass(frozen=True)
class Command:
    """One tick's output.

    :ivar tick: k.  :ivar time: task time t_k, s.
    :ivar velocity: joint velocity command, shape (n,), rad/s.
    :ivar position: q + velocity * period, shape (n,), rad (where the joints should be next).
    :ivar desired_position: x_d(t_k), shape (3,), m.
    :ivar actual_position: p_e(q measured), shape (3,), m.
    :ivar c: coefficient used, rad^2/(m^3 s).
    :ivar mode: tracking, reduced, finished or singular.
    :ivar locked: indices of the joints treated as locked.
    :ivar jump: step of the command at a switch of the locked set, shape (n,), rad/s, else None.
    """

    tick: int
    time: float
    velocity: np.ndarray
    position: np.ndarray
    desired_position: np.ndarray
    actual_position: np.ndarray
    c: float
    mode: str
    locked: tuple[int, ...]
    jump: np.ndarray | None = None


class OnlinePlanner:
    """Stateful tick-by-tick planner over the core (no ROS)."""

    def __init__(self, model: ArmModel, path: TaskPath, coefficient: Callable[[float], float],
                 *, period_s: float) -> None:
        """Plan ``path`` for ``model`` with c = coefficient(t), one tick every ``period_s``."""
        if not period_s > 0:
            raise ValueError(f'period_s must be > 0, got {period_s}')
        self.model, self.path, self.coefficient = model, path, coefficient
        self.period_s = float(period_s)
        self._locked: tuple[int, ...] = ()
        self._switch_pending = False
        self._previous = np.zeros(model.n_joints)

    @property
    def locked(self) -> tuple[int, ...]:
        """Indices of the joints currently treated as locked."""
        return self._locked

    def set_locked(self, locked: set[int] | tuple[int, ...]) -> bool:
        """Use the reduced Jacobian for ``locked`` from the next tick; True if it changed."""
        new = tuple(sorted(int(k) for k in locked))
        healthy_mask(self.model.n_joints, new)
        if new == self._locked:
            return False
        self._locked, self._switch_pending = new, True
        return True

    def step(self, tick: int, q: np.ndarray) -> Command:
        """Compute the command of tick ``tick`` from the measured joint angles ``q`` (rad)."""
        t = tick * self.period_s
        q = np.asarray(q, dtype=float)
        desired, xd = self.path.at(t)
        healthy = healthy_mask(self.model.n_joints, self._locked)
        c = 0.0
        if t >= self.path.duration:
            mode = FINISHED
            terms = rate_terms(self.model, q, np.zeros(3), healthy)
            velocity = np.zeros(self.model.n_joints)
        else:
            c = float(self.coefficient(t))
            terms = rate_terms(self.model, q, xd, healthy)
            velocity = terms.command(c)
            mode = REDUCED if self._locked else TRACKING
            if not np.all(np.isfinite(velocity)):
                velocity, mode = np.zeros(self.model.n_joints), SINGULAR
        jump = None
        if self._switch_pending:
            jump, self._switch_pending = velocity - self._previous, False
        self._previous = velocity
        return Command(tick=tick, time=t, velocity=velocity, position=q + velocity *
                       self.period_s, desired_position=desired,
                       actual_position=terms.position, c=c, mode=mode, locked=self._locked,
                       jump=jump)
