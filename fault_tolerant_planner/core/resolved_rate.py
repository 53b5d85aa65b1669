"""Compensated resolved-rate law (eq. 16-18, 29), batched over configurations.

Before a lock (all joints healthy) and after it (J replaced by the reduced ^kJ, eq. 2):

    qd = J^+ xd + c (I - J^+ J) grad w,

with J the position Jacobian (r = 3), J^+ = J^T (J J^T)^-1, w = sqrt(det(J J^T)) and grad w its
gradient over the healthy joints (eq. 21-25). The command is affine in c, so the two terms are
kept apart and one evaluation serves every value of c at that configuration. Locked joints get
velocity 0. Units: c in rad^2/(m^3 s), so that c grad w (m^3/rad) is in rad/s.

The paper prints eq. (18) with ``^kJ)^+`` and a dropped bracket; it is read as written here.
"""

from dataclasses import dataclass

import numpy as np

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.kinematics import joint_frames
from fault_tolerant_planner.core.manipulability import (
    gram_inverse_and_det, position_manipulability_gradient)
from fault_tolerant_planner.core.vector3 import cross, dot


@dataclass(frozen=True)
class RateTerms:
    """The two parts of the compensated command at a batch of configurations.

    :ivar task: J^+ xd zero-padded at the locked joints, shape (..., n), rad/s.
    :ivar null: (I - J^+ J) grad w zero-padded, shape (..., n), m^3/rad; times c (units
        rad^2/(m^3 s)) it is a joint velocity in rad/s.
    :ivar w: (reduced) manipulability, shape (...), m^3; nan where the Jacobian is singular.
    :ivar position: end-effector position p_e(q), shape (..., 3), m.
    """

    task: np.ndarray
    null: np.ndarray
    w: np.ndarray
    position: np.ndarray

    def command(self, c: np.ndarray | float) -> np.ndarray:
        """Joint velocity command task + c * null, shape (..., n), rad/s (eq. 18, 29)."""
        return self.task + np.asarray(c, dtype=float)[..., None] * self.null


def rate_terms(model: ArmModel, q: np.ndarray, xd: np.ndarray, healthy: np.ndarray
               ) -> RateTerms:
    """Evaluate the resolved-rate terms.

    :param model: the arm.
    :param q: joint angles, shape (..., n), rad.
    :param xd: desired end-effector velocity, shape (..., 3), m/s.
    :param healthy: healthy-joint mask, shape (n,); all True before a lock.
    :return: :class:`RateTerms`; nan where the (reduced) Jacobian is singular.
    """
    frames = joint_frames(model, q)
    axes = frames.axes
    columns = cross(axes, frames.end_effector[..., None, :] - frames.origins)   # (..., n, 3)
    if not healthy.all():
        columns = np.where(healthy[:, None], columns, 0.0)
    inverse, det = gram_inverse_and_det(np.swapaxes(columns, -1, -2) @ columns)
    pinv_rows = columns @ inverse                                               # (..., n, 3)
    with np.errstate(invalid='ignore'):
        w = np.sqrt(np.where(det > 0, det, np.nan))
    grad = position_manipulability_gradient(columns, axes, pinv_rows, w)
    if not healthy.all():
        grad = np.where(healthy, grad, 0.0)
    task = dot(pinv_rows, np.asarray(xd, dtype=float)[..., None, :])
    jacobian_grad = np.einsum('...la,...l->...a', columns, grad)
    null = grad - dot(pinv_rows, jacobian_grad[..., None, :])
    return RateTerms(task=task, null=null, w=w, position=frames.end_effector)
