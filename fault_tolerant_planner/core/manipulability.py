"""
Manipulability w = sqrt(det(J J^T)) and its analytic gradient (eq. 21-25), batched.

With A = J J^T (r x r) and J^+ = J^T A^-1, Jacobi's formula d det A = det A tr(A^-1 dA) and
dA/dq_i = H_i J^T + J H_i^T (eq. 24, H_i = dJ/dq_i) give the closed form used here:

    dw/dq_i = (w / 2) tr(A^-1 dA/dq_i) = w tr(J^+ H_i),

equivalent to the paper's row-by-row determinant expansion (eq. 23, 25) and cheaper. For the
reduced manipulability ^kw (eq. 21) J and H are restricted to the healthy joints, both as
columns and as differentiation variables. Units for the position Jacobian (r = 3, J in m/rad,
rad taken as dimensionless): w in m^3, dw/dq in m^3/rad.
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


def position_manipulability_gradient(columns: np.ndarray, axes: np.ndarray,
                                     pseudoinverse_rows: np.ndarray, w: np.ndarray
                                     ) -> np.ndarray:
    """
    Gradient of the position manipulability in O(n), from the closed-form Hessian.

    With H[:, l, i] = z_i x j_l (i <= l) and z_l x j_i (i > l) (see :mod:`kinematics`) and
    rows J^+_l of the pseudoinverse, dw/dq_i = w tr(J^+ H_i) becomes, by the scalar triple
    product,

        dw/dq_i = w ( z_i . sum_{l >= i} (j_l x J^+_l)  +  j_i . sum_{l < i} (J^+_l x z_l) ).

    Locked joints are handled by passing zero rows for them in ``pseudoinverse_rows``; their
    own entries of the result must then be discarded.

    :param columns: Jacobian columns j_l as rows, shape (..., n, 3), m/rad.
    :param axes: joint axes z_l, shape (..., n, 3).
    :param pseudoinverse_rows: J^+ rows, shape (..., n, 3), rad/m.
    :param w: manipulability, shape (...), m^3.
    :return: dw/dq, shape (..., n), m^3/rad.
    """
    suffix = np.cumsum(cross(columns, pseudoinverse_rows)[..., ::-1, :], axis=-2)[..., ::-1, :]
    terms = cross(pseudoinverse_rows, axes)
    prefix = np.cumsum(terms, axis=-2) - terms
    return w[..., None] * (dot(axes, suffix) + dot(columns, prefix))
