"""
Manipulability w = sqrt(det(J J^T)) and its analytic gradient (eq. 21-25), batched.

With A = J J^T (r x r) and J^+ = J^T A^-1, Jacobi's formula d det A = det A tr(A^-1 dA) and
dA/dq_i = H_i J^T + J H_i^T (eq. 24, H_i = dJ/dq_i) give the closed form used here:

    dw/dq_i = (w / 2) tr(A^-1 dA/dq_i) = w tr(J^+ H_i),

equivalent to the paper's row-by-row determinant expansion (eq. 23, 25) and cheaper. For the
reduced manipulability ^kw (eq. 21) J and H are restricted to the healthy joints, both as
columns and as differentiation variables. Units for the position Jacobian (r = 3, J in m/rad,
rad taken as dimensionless): w in m^3, dw/dq in m^3/rad.

For the position Jacobian the Hessian is closed-form, H[:, l, i] = z_i x j_l (i <= l) and
z_l x j_i (i > l) (see :mod:`kinematics`), and with the rows J^+_l of the pseudoinverse the
scalar triple product turns w tr(J^+ H_i) into an O(n) sum,

    dw/dq_i = w ( z_i . sum_{l >= i} (j_l x J^+_l)  +  j_i . sum_{l < i} (J^+_l x z_l) ),

the form the planner's rate terms evaluate (:mod:`resolved_rate`, :mod:`rate_kernel`; checked
against central differences in ``test_fast_paths``). Locked joints: zero rows J^+_l.
"""

from dataclasses import dataclass

from fault_tolerant_planner.core.vector3 import cross, dot
import numpy as np

_NEXT = np.array([1, 2, 0])
_PREV = np.array([2, 0, 1])


@dataclass(frozen=True)
class Manipulability:
    """
    Manipulability of a batch of Jacobians and the quantities computed on the way.

    :ivar w: manipulability, shape (...), m^3 for r = 3.
    :ivar gradient: dw/dq over the Jacobian's columns, shape (..., m), m^3/rad.
    :ivar pseudoinverse: J^+ = J^T (J J^T)^-1, shape (..., m, r), rad/m.
    """

    w: np.ndarray
    gradient: np.ndarray
    pseudoinverse: np.ndarray


def gram_inverse_and_det(gram: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    Inverse and determinant of symmetric matrices A, shape (..., r, r).

    3x3 matrices use the adjugate (exact, and much faster than LAPACK on small batches);
    other sizes use :func:`numpy.linalg.inv`. A singular A gives inf/nan entries, not an error.
    """
    if gram.shape[-1] != 3:
        det = np.linalg.det(gram)
        with np.errstate(all='ignore'):
            inverse = np.linalg.inv(np.where((det > 0)[..., None, None], gram, np.nan))
        return inverse, det
    # Rows of the cofactor matrix are cross products of the other two rows.
    cofactors = cross(gram.take(_NEXT, axis=-2), gram.take(_PREV, axis=-2))
    det = dot(gram[..., 0, :], cofactors[..., 0, :])
    with np.errstate(all='ignore'):
        return np.swapaxes(cofactors, -1, -2) / det[..., None, None], det


def manipulability(jacobian: np.ndarray) -> np.ndarray:
    """Return the manipulability sqrt(det(J J^T)) of Jacobians (..., r, m); 0 at rank loss."""
    det = np.linalg.det(jacobian @ np.swapaxes(jacobian, -1, -2))
    return np.sqrt(np.clip(det, 0.0, None))


def manipulability_with_gradient(jacobian: np.ndarray, derivative: np.ndarray
                                 ) -> Manipulability:
    """
    Return the manipulability, its gradient and the pseudoinverse.

    :param jacobian: J, shape (..., r, m).
    :param derivative: H[..., :, l, i] = dJ[:, l]/dq_i, shape (..., r, m, m).
    :return: :class:`Manipulability`; where det(J J^T) <= 0 the entries are nan.
    """
    jacobian_t = np.swapaxes(jacobian, -1, -2)
    inverse, det = gram_inverse_and_det(jacobian @ jacobian_t)
    pseudoinverse = jacobian_t @ inverse
    with np.errstate(invalid='ignore'):
        w = np.sqrt(np.where(det > 0, det, np.nan))
    trace = np.einsum('...la,...ali->...i', pseudoinverse, derivative)
    return Manipulability(w=w, gradient=w[..., None] * trace, pseudoinverse=pseudoinverse)
