"""
Safety layer of the online command: damped least squares near singularities, limits.

* **Singular (reduced) Jacobian.** Below a threshold sigma_0 on the smallest singular value of
  the task Jacobian, the pseudoinverse is replaced by damped least squares (Nakamura and
  Hanafusa 1986; damping after Maciejewski and Klein 1988):

      qd = J^T (J J^T + lambda^2 I)^-1 xd,
      lambda^2 = (1 - (sigma_min / sigma_0)^2) lambda_max^2,

  and the null-space term is dropped (its gradient of w is meaningless there). Fewer than
  three healthy joints cannot follow a 3-D position at all: the command is zero.
* **Limits of eq. (12).** The whole command is scaled by the largest s in [0, 1] with
  |s qd_j| <= qd_max_j and |s qd_j - qd_prev_j| <= qdd_max_j dt for every joint j, so its
  direction is kept; if no s meets the acceleration bound, the s that least exceeds it is used.
* **Position limits.** s is also capped so that the next tick's angle q_j + s qd_j dt stays in
  [lower_j, upper_j] for every joint (:func:`position_scale`); a joint at (or past) a limit
  and commanded outwards forces s = 0. The cap is hard: the acceleration bound gives way to it.
"""

from dataclasses import dataclass

import numpy as np

TASK_DIMENSION = 3


@dataclass(frozen=True)
class SafetySettings:
    """
    Thresholds of the safety layer.

    :ivar singular_value_threshold: sigma_0, m/rad.
    :ivar max_damping: lambda_max, m/rad.
    """

    singular_value_threshold: float = 0.1
    max_damping: float = 0.05


def damped_task_velocity(jacobian: np.ndarray, xd: np.ndarray, settings: SafetySettings
                         ) -> tuple[np.ndarray, float, float]:
    """
    Damped least-squares joint velocity for the healthy columns.

    :param jacobian: reduced position Jacobian, shape (3, m), m/rad.
    :param xd: desired end-effector velocity, shape (3,), m/s.
    :return: velocity over the healthy joints (shape (m,), rad/s), sigma_min (m/rad) and the
        damping lambda (m/rad, 0 when not damped).
    """
    sigma_min = float(np.linalg.svd(jacobian, compute_uv=False)[-1]) \
        if jacobian.shape[1] >= TASK_DIMENSION else 0.0
    ratio = min(sigma_min / settings.singular_value_threshold, 1.0)
    damping = settings.max_damping * np.sqrt(1.0 - ratio**2)
    gram = jacobian @ jacobian.T + damping**2 * np.eye(jacobian.shape[0])
    return jacobian.T @ np.linalg.solve(gram, xd), sigma_min, float(damping)


def limit_scale(velocity: np.ndarray, previous: np.ndarray, velocity_limit: np.ndarray,
                step_limit: np.ndarray, *, cap: float = 1.0) -> float:
    """
    Largest s in [0, cap] keeping s * velocity within the speed and step limits.

    :param velocity: command, shape (n,), rad/s.  :param previous: last command, rad/s.
    :param velocity_limit: qd_max, shape (n,), rad/s.
    :param step_limit: qdd_max * dt, shape (n,), rad/s.
    :param cap: upper bound of s in [0, 1] never exceeded, e.g. from :func:`position_scale`.
    """
    upper = min(1.0, max(float(cap), 0.0))
    moving = np.abs(velocity) > 0
    if moving.any():
        upper = min(upper, float(np.min(velocity_limit[moving] / np.abs(velocity[moving]))))
    # |s v - p| <= A  <=>  s in [(p - A) / v, (p + A) / v] (ends swapped for v < 0).
    lo, hi = 0.0, upper
    for v, p, a in zip(velocity, previous, step_limit):
        if v == 0.0:
            if abs(p) > a:
                return _least_violation(velocity, previous, step_limit, upper)
            continue
        ends = sorted(((p - a) / v, (p + a) / v))
        lo, hi = max(lo, ends[0]), min(hi, ends[1])
    if lo > hi:
        return _least_violation(velocity, previous, step_limit, upper)
    return hi


def _least_violation(velocity, previous, step_limit, upper) -> float:
    """Return the s in [0, upper] that minimises the largest step-limit excess."""
    candidates = np.linspace(0.0, upper, 201)
    excess = np.abs(candidates[:, None] * velocity - previous) - step_limit
    return float(candidates[np.argmin(excess.max(axis=1))])


def position_scale(velocity: np.ndarray, position: np.ndarray, lower: np.ndarray,
                   upper: np.ndarray, period: float, names: tuple[str, ...]
                   ) -> tuple[float, str]:
    """
    Return the largest s in [0, 1] with lower <= q + s qd period <= upper, and why.

    Only moving joints bound s: s <= (upper_j - q_j) / (qd_j period) for qd_j > 0 and
    (lower_j - q_j) / (qd_j period) for qd_j < 0, a negative room (a joint past its limit
    and commanded further out) counting as 0. A joint past its limit commanded back inwards
    is not held back.

    :param velocity: command qd, shape (n,), rad/s.
    :param position: measured q, shape (n,), rad.
    :param lower: lower position limits, shape (n,), rad (-inf: none).
    :param upper: upper position limits, shape (n,), rad (inf: none).
    :param period: time until the next command, s.
    :param names: joint names, for the reason.
    :return: s, and ``''`` if s = 1 or the joint that bounds it, e.g.
        ``'panda_joint4 at its upper limit -0.0698 rad, commanded outwards'``.
    """
    velocity = np.asarray(velocity, dtype=float)
    position = np.asarray(position, dtype=float)
    room = np.where(velocity > 0, upper - position, lower - position)   # rad, signed
    with np.errstate(divide='ignore', invalid='ignore'):
        bound = np.where(velocity != 0, np.maximum(room / (velocity * period), 0.0), np.inf)
    j = int(np.argmin(bound))
    if not bound[j] < 1.0:
        return 1.0, ''
    side, limit = ('upper', upper[j]) if velocity[j] > 0 else ('lower', lower[j])
    if bound[j] == 0.0:
        return 0.0, f'{names[j]} at its {side} limit {limit:.4g} rad, commanded outwards'
    return float(bound[j]), (f'{names[j]} {abs(limit - position[j]):.3g} rad from its {side} '
                             f'limit {limit:.4g} rad')
