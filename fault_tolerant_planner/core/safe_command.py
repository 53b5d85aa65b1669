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
                step_limit: np.ndarray) -> float:
    """
    Largest s in [0, 1] keeping s * velocity within the speed and step limits.

    :param velocity: command, shape (n,), rad/s.  :param previous: last command, rad/s.
    :param velocity_limit: qd_max, shape (n,), rad/s.
    :param step_limit: qdd_max * dt, shape (n,), rad/s.
    """
    upper = 1.0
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
