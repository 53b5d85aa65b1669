"""
The planner's tick: the compensated resolved-rate command from a measured configuration.

Task time advances by one period per tick (t_k = k * period, k = 0, 1, ...), so the command
sequence is that of eq. (18)/(29) evaluated at the *measured* q. A change of the locked set is
applied from the next tick on (reduced Jacobian, locked joints commanded 0); the step of the
command at that tick is the velocity jump of eq. (14) as the planner sees it. After the task
time T the planner holds zero velocity. A lock reported while the arm is at rest (before the first
tick, or after T) changes the locked set but makes no switch and no jump: there is no motion to
compensate. Every command passes the safety layer of
:mod:`safe_command`: damped least squares near a singular (reduced) Jacobian, zero when fewer
than three joints are healthy, and scaling to the joint limits of eq. (12) and to the position
limits (no joint passes its limit by the next tick).

Drift-free tracking with task-space feedback (beyond the paper). The paper integrates open loop
(eq. 19) and accepts the drift. With the commanded task velocity

    xd_cmd(t_s) = xd_d(t_s) + K (x_d(t_s) - p_e(q_s)),

the Euler-integrated error obeys e_{s+1} = (1 - K dt) e_s + d_s, with d_s the one-step drift
of the open-loop law (of order 1e-5 m here): it stays near d / (K dt) instead of summing up.
The default K = :data:`DEFAULT_GAIN` = 5 1/s (K dt = 0.25 at 20 Hz) keeps the error under
1 mm with margin (0.7 mm in the 4.3 scenario, 0.84 mm with K = 4), is an eighth of the
discrete stability bound 2 / dt, and stays insensitive to measurement latency
(K * 10 ms = 0.05), provided the error is taken at the measurement's own time (``step``'s
``measurement_age_s``; the planner node passes it). The feedback term is small at a lock
(K times a sub-millimetre error), so the jump of eq. (14) and its compensation are kept.
``feedback_gain = 0`` is the paper's open loop. Offline runs with feedback:
:func:`delayed_lock.simulate_loop`.
"""

from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.joint_lock import healthy_mask, pad_locked
from fault_tolerant_planner.core.kinematics import joint_frames, position_jacobian_from_frames
from fault_tolerant_planner.core.path import TaskPath
from fault_tolerant_planner.core.resolved_rate import rate_terms
from fault_tolerant_planner.core.safe_command import (
    damped_task_velocity, limit_scale, position_scale, SafetySettings, TASK_DIMENSION)
import numpy as np

DEFAULT_GAIN = 5.0   # 1/s, task-space feedback gain K (see the module docstring)


class Mode(StrEnum):
    """What a command is (its value is the word logged and reported on diagnostics)."""

    IDLE = 'idle'
    """Before the task's first tick (no command yet)."""
    TRACKING = 'tracking'
    """The compensated law with every joint healthy."""
    REDUCED = 'reduced'
    """The compensated law on the reduced Jacobian of the locked set."""
    DAMPED = 'damped'
    """Near-singular Jacobian: damped least squares, no null-space term."""
    INFEASIBLE = 'infeasible'
    """Too few healthy joints, or a non-finite command: zero."""
    STALE = 'stale'
    """No fresh joint state: zero, task time paused."""
    FINISHED = 'finished'
    """After the task time T: zero."""


AT_REST = frozenset({Mode.IDLE, Mode.FINISHED})
"""Modes in which the arm is commanded to rest because there is no task to follow."""


@dataclass(frozen=True)
class Command:
    """
    One tick's output.

    :ivar tick: k.  :ivar time: task time t_k, s.
    :ivar velocity: joint velocity command, shape (n,), rad/s.
    :ivar position: q + velocity * period, shape (n,), rad (where the joints should be next).
    :ivar desired_position: x_d(t_k), shape (3,), m.
    :ivar actual_position: p_e(q measured), shape (3,), m.
    :ivar c: coefficient used, rad^2/(m^3 s).
    :ivar mode: see :class:`Mode`.
    :ivar locked: indices of the joints treated as locked.
    :ivar jump: step of the command at a switch of the locked set, shape (n,), rad/s, else None.
    :ivar scale: factor applied to meet the joint limits (1: none).
    :ivar sigma_min: smallest singular value of the task Jacobian, m/rad (nan if not computed).
    :ivar reason: why the command is not the plain law, or ''.
    """

    tick: int
    time: float
    velocity: np.ndarray
    position: np.ndarray
    desired_position: np.ndarray
    actual_position: np.ndarray
    c: float
    mode: Mode
    locked: tuple[int, ...]
    jump: np.ndarray | None = None
    scale: float = 1.0
    sigma_min: float = float('nan')
    reason: str = ''


class OnlinePlanner:
    """Stateful tick-by-tick planner over the core (no ROS)."""

    def __init__(self, model: ArmModel, path: TaskPath, coefficient: Callable[[float], float],
                 *, period_s: float, safety: SafetySettings = SafetySettings(),
                 feedback_gain: float = 0.0) -> None:
        """
        Plan ``path`` for ``model`` with c = coefficient(t), one tick every ``period_s``.

        :param feedback_gain: K of xd_cmd = xd_d + K (x_d - p_e), 1/s (0: the paper's open
            loop; see the module docstring and :data:`DEFAULT_GAIN`).
        """
        if not period_s > 0:
            raise ValueError(f'period_s must be > 0, got {period_s}')
        if not 0 <= feedback_gain < 2 / period_s:
            raise ValueError(f'feedback_gain must be in [0, {2 / period_s}) 1/s, got '
                             f'{feedback_gain}')
        self.feedback_gain = float(feedback_gain)
        self.model, self.path, self.coefficient = model, path, coefficient
        self.period_s = float(period_s)
        self.safety = safety
        self._locked: tuple[int, ...] = ()
        self._switch_pending = False
        self._previous = np.zeros(model.n_joints)
        self._last_mode = Mode.IDLE

    @property
    def at_rest(self) -> bool:
        """Return True before the first tick and after the end (a lock then makes no switch)."""
        return self._last_mode in AT_REST

    @property
    def locked(self) -> tuple[int, ...]:
        """Return the indices of the joints currently treated as locked."""
        return self._locked

    def set_locked(self, locked: set[int] | tuple[int, ...]) -> bool:
        """
        Use the reduced Jacobian for ``locked`` from the next tick; True if it changed.

        While :attr:`at_rest` the set changes but no switch (and no jump) is reported.
        """
        new = tuple(sorted(int(k) for k in locked))
        healthy_mask(self.model.n_joints, new)
        if new == self._locked:
            return False
        self._locked, self._switch_pending = new, not self.at_rest
        return True

    def hold(self, tick: int, q: np.ndarray, reason: str) -> Command:
        """Zero command (e.g. while the joint states are stale); task time does not advance."""
        return self._finish(tick, np.asarray(q, dtype=float), np.zeros(self.model.n_joints),
                            0.0, Mode.STALE, reason=reason)

    def step(self, tick: int, q: np.ndarray, *, measurement_age_s: float = 0.0) -> Command:
        """
        Compute the command of tick ``tick`` from the measured joint angles ``q`` (rad).

        :param measurement_age_s: how long ago ``q`` was measured, s; the feedback compares
            p_e(q) with the desired position of that instant, not of the tick.
        """
        t = tick * self.period_s
        q = np.asarray(q, dtype=float)
        _, xd = self.path.at(t)
        desired = self.path.at(t - max(measurement_age_s, 0.0))[0]
        healthy = healthy_mask(self.model.n_joints, self._locked)
        n = self.model.n_joints
        if t >= self.path.duration:
            return self._finish(tick, q, np.zeros(n), 0.0, Mode.FINISHED, t=t)
        if healthy.sum() < TASK_DIMENSION:
            return self._finish(tick, q, np.zeros(n), 0.0, Mode.INFEASIBLE, t=t, reason=(
                f'{healthy.sum()} healthy joints cannot follow a 3-D position'))
        frames = joint_frames(self.model, q)
        xd = xd + self.feedback_gain * (desired - frames.end_effector)
        jacobian = position_jacobian_from_frames(frames)[:, healthy]
        sigma_min = float(np.linalg.svd(jacobian, compute_uv=False)[-1])
        if sigma_min < self.safety.singular_value_threshold:
            velocity, sigma_min, damping = damped_task_velocity(jacobian, xd, self.safety)
            return self._finish(tick, q, pad_locked(velocity, healthy), 0.0, Mode.DAMPED, t=t,
                                sigma_min=sigma_min, position=frames.end_effector, reason=(
                                    f'sigma_min {sigma_min:.3g} m/rad below '
                                    f'{self.safety.singular_value_threshold} m/rad: damped '
                                    f'least squares, lambda {damping:.3g} m/rad'))
        c = float(self.coefficient(t))
        velocity = rate_terms(self.model, q, xd, healthy).command(c)
        mode = Mode.REDUCED if self._locked else Mode.TRACKING
        return self._finish(tick, q, velocity, c, mode, t=t,
                            sigma_min=sigma_min, position=frames.end_effector)

    def _finish(self, tick: int, q: np.ndarray, velocity: np.ndarray, c: float, mode: Mode, *,
                t: float | None = None, sigma_min: float = float('nan'), reason: str = '',
                position: np.ndarray | None = None) -> Command:
        """Apply the limits, remember the command, report a switch, build the Command."""
        t = tick * self.period_s if t is None else t
        if not np.all(np.isfinite(velocity)):
            velocity, mode, reason = np.zeros(self.model.n_joints), Mode.INFEASIBLE, \
                'non-finite command'
        velocity = np.where(healthy_mask(self.model.n_joints, self._locked), velocity, 0.0)
        model = self.model
        cap, binding = position_scale(velocity, q, model.position_lower, model.position_upper,
                                      self.period_s, model.joint_names)
        scale = limit_scale(velocity, self._previous, model.velocity_limit,
                            model.acceleration_limit * self.period_s, cap=cap)
        if scale < 1.0:
            velocity = velocity * scale
            reason = (reason + '; ' if reason else '') + f'scaled by {scale:.3f} to the limits'
            if binding and scale >= cap:
                reason += f' ({binding})'
        jump = None
        if self._switch_pending:
            jump, self._switch_pending = velocity - self._previous, False
        self._previous = velocity
        self._last_mode = mode
        desired, _ = self.path.at(t)
        return Command(tick=tick, time=t, velocity=velocity,
                       position=q + velocity * self.period_s, desired_position=desired,
                       actual_position=(joint_frames(self.model, q).end_effector
                                        if position is None else position), c=c, mode=mode,
                       locked=self._locked, jump=jump, scale=scale, sigma_min=sigma_min,
                       reason=reason)
