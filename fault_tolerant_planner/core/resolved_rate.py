"""
Compensated resolved-rate law (eq. 16-18, 29) at any batch of configurations.

Before a lock (all joints healthy) and after it (J replaced by the reduced ^kJ, eq. 2):

    qd = J^+ xd + c (I - J^+ J) grad w,

with J the position Jacobian (r = 3), J^+ = J^T (J J^T)^-1, w = sqrt(det(J J^T)) and grad w its
gradient over the healthy joints (eq. 21-25). The command is affine in c, so the two terms are
kept apart and one evaluation serves every value of c at that configuration. Locked joints get
velocity 0. Units: c in rad^2/(m^3 s), so that c grad w (m^3/rad) is in rad/s.

The paper prints eq. (18) with ``^kJ)^+`` and a dropped bracket; it is read as written here.

The terms are evaluated by the compiled kernel of :mod:`rate_kernel`, the package's one
implementation of the rate law, for a single configuration (the planner's tick) and for a
batch alike.
"""

from dataclasses import dataclass

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.rate_kernel import rate_terms_kernel
import numpy as np


@dataclass(frozen=True)
class RateTerms:
    """
    The two parts of the compensated command at a batch of configurations.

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
    """
    Evaluate the resolved-rate terms.

    :param model: the arm.
    :param q: joint angles, shape (..., n), rad.
    :param xd: desired end-effector velocity, shape (..., 3), m/s.
    :param healthy: healthy-joint mask, shape (n,); all True before a lock.
    :return: :class:`RateTerms`; nan where the (reduced) Jacobian is singular.
    """
    q = np.asarray(q, dtype=float)
    xd = np.asarray(xd, dtype=float)
    healthy = np.asarray(healthy, dtype=bool)
    shape, n = q.shape[:-1], q.shape[-1]
    if n != model.n_joints or healthy.shape != (n,) or xd.shape[-1:] != (3,):
        raise ValueError(f'{model.name} has {model.n_joints} joints: q must have shape '
                         f'(..., {model.n_joints}), xd (..., 3) and the healthy-joint mask '
                         f'({model.n_joints},); got {q.shape}, {xd.shape}, {healthy.shape}')
    wide = np.broadcast_shapes(shape, xd.shape[:-1])
    if wide != shape:
        # xd has more batch entries than q: only the task term takes the broadcast shape.
        terms = rate_terms(model, q, np.zeros(3), healthy)
        return RateTerms(task=rate_terms(model, np.broadcast_to(q, wide + (n,)), xd,
                                         healthy).task,
                         null=terms.null, w=terms.w, position=terms.position)
    task, null, w, end = rate_terms_kernel(model, q.reshape(-1, n),
                                           np.broadcast_to(xd, shape + (3,)).reshape(-1, 3),
                                           healthy)
    return RateTerms(task=task.reshape(shape + (n,)), null=null.reshape(shape + (n,)),
                     w=np.reshape(w, shape) if shape else w[0],
                     position=end.reshape(shape + (3,)))
