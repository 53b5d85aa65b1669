"""
Compensated resolved-rate law (eq. 16-18, 29), batched over configurations.

Before a lock (all joints healthy) and after it (J replaced by the reduced ^kJ, eq. 2):

    qd = J^+ xd + c (I - J^+ J) grad w,

with J the position Jacobian (r = 3), J^+ = J^T (J J^T)^-1, w = sqrt(det(J J^T)) and grad w its
gradient over the healthy joints (eq. 21-25). The command is affine in c, so the two terms are
kept apart and one evaluation serves every value of c at that configuration. Locked joints get
velocity 0. Units: c in rad^2/(m^3 s), so that c grad w (m^3/rad) is in rad/s.

The paper prints eq. (18) with ``^kJ)^+`` and a dropped bracket; it is read as written here.

Batches are evaluated with the batch on the last axis (see :func:`kinematics.frame_chain`),
the form the offline work needs. A single configuration (the planner's tick) is evaluated by
:func:`rate_terms_single` in plain numpy on (n, 3) arrays, in the textbook form; the two paths
agree to rounding.
"""

from dataclasses import dataclass

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.kinematics import (
    chain_axes, chain_constants, frame_chain, workspace)
from fault_tolerant_planner.core.vector3 import cross
import numpy as np

# Cofactors c_ab (ab = 00, 01, 02, 11, 12, 22) of the Gram matrix g (row-major 3 x 3) as
# g[P] g[Q] - g[R] g[S]: the rows of the adjugate are cross products of rows of g.
_COFACTOR = np.array([4, 5, 1, 8, 2, 0,      # P
                      8, 2, 5, 0, 1, 4,      # Q
                      5, 1, 4, 2, 5, 1,      # R
                      5, 8, 2, 2, 0, 1])     # S
# The full symmetric 3 x 3 inverse from its unique entries (00, 01, 02, 11, 12, 22).
_SYMMETRIC = np.array([0, 1, 2, 1, 3, 4, 2, 4, 5])
# Larger batches are evaluated in chunks of this many configurations, which stay in cache.
_CHUNK = 512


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


def locked_joints(healthy: np.ndarray) -> np.ndarray | None:
    """Return the locked joints of a healthy-joint mask (shape (n,)), or None if none."""
    key = healthy.tobytes()
    if key not in _LOCKED:
        _LOCKED[key] = None if healthy.all() else np.flatnonzero(~healthy)
    return _LOCKED[key]


_LOCKED: dict = {}


def rate_terms_batch_last(model: ArmModel, q: np.ndarray, xd: np.ndarray,
                          healthy: np.ndarray) -> tuple[np.ndarray, ...]:
    """
    Evaluate the rate terms of B configurations with the batch on the last axis.

    Batches of more than ``_CHUNK`` configurations are evaluated a chunk at a time.

    :param q: joint angles, shape (B, n), rad.
    :param xd: desired velocity, shape (3, B) or (3, 1), m/s.
    :param healthy: healthy-joint mask, shape (n,).
    :return: task (n, B) rad/s, null (n, B) m^3/rad, w (B,) m^3 and p_e (3, B) m.
    """
    if len(q) <= _CHUNK:
        return _rate_terms_chunk(model, q, xd, healthy)
    parts = [_rate_terms_chunk(model, q[start:start + _CHUNK],
                               xd if xd.shape[1] == 1 else xd[:, start:start + _CHUNK], healthy)
             for start in range(0, len(q), _CHUNK)]
    return tuple(np.concatenate(v, axis=-1) for v in zip(*parts))


def _rate_terms_chunk(model: ArmModel, q: np.ndarray, xd: np.ndarray, healthy: np.ndarray
                      ) -> tuple[np.ndarray, ...]:
    """Evaluate :func:`rate_terms_batch_last` on one chunk of configurations."""
    n, batch = q.shape[1], q.shape[0]
    frames = frame_chain(model, q, last_rotation=False,
                         out=workspace('frames', (n + 1, 3, 4, batch)))
    axes, origins, end = chain_axes(model, frames)
    locked = locked_joints(healthy)
    # Per joint [j_l; z_l] and J^+_l with the components extended cyclically to (0, 1, 2, 0, 1),
    # so that x[k + 1] and x[k + 2] of a 3-vector are slices of it.
    stack = workspace('stack', (n, 2, 5, batch))
    lever = workspace('lever', (n, 5, batch))
    pinv = workspace('pinv', (n, 5, batch))
    np.subtract(end, origins, out=lever[:, :3])
    lever[:, 3:] = lever[:, :2]
    stack[:, 1, :3] = axes
    stack[:, 1, 3:] = axes[:, :2]
    axes_x, columns = stack[:, 1], stack[:, 0, :3]
    np.multiply(axes_x[:, 1:4], lever[:, 2:5], out=columns)
    columns -= np.multiply(axes_x[:, 2:5], lever[:, 1:4], out=lever[:, :3])
    if locked is not None:
        columns[locked] = 0.0
    stack[:, 0, 3:] = stack[:, 0, :2]
    gram = np.einsum('lab,lcb->acb', columns, columns).reshape(9, batch)
    factors = gram.take(_COFACTOR, axis=0).reshape(4, 6, batch)
    cofactors = factors[0] * factors[1]
    cofactors -= factors[2] * factors[3]
    det = np.add.reduce(gram[:3] * cofactors[:3], axis=0)
    regular = det > 0
    w = np.sqrt(np.where(regular, det, np.nan))
    if regular.all():
        cofactors /= det
    else:
        with np.errstate(all='ignore'):
            cofactors /= det
    np.einsum('lkb,kab->lab', columns, cofactors.take(_SYMMETRIC, axis=0).reshape(3, 3, batch),
              out=pinv[:, :3])
    pinv[:, 3:] = pinv[:, :2]
    task = np.einsum('lab,ab->lb', pinv[:, :3], xd)
    # dw/dq_i = w (z_i . U_i - j_i . (S_0 - S_i)) with the suffix sums U_i of j_l x J+_l and
    # S_i of z_l x J+_l over l >= i (S_0 - S_i sums l < i).
    sums = stack[:, :, 1:4] * pinv[:, None, 2:5]
    sums -= np.multiply(stack[:, :, 2:5], pinv[:, None, 1:4], out=workspace(
        'products', sums.shape))
    for i in range(n - 2, -1, -1):
        sums[i] += sums[i + 1]
    grad = np.add.reduce(np.multiply(axes, sums[:, 0], out=lever[:, :3]), axis=1)
    prefix = np.subtract(sums[0, 1], sums[:, 1], out=lever[:, :3])
    grad -= np.add.reduce(np.multiply(columns, prefix, out=prefix), axis=1)
    grad *= w
    if locked is not None:
        grad[locked] = 0.0
    jacobian_grad = np.einsum('lab,lb->ab', columns, grad)
    null = grad - np.einsum('lab,ab->lb', pinv[:, :3], jacobian_grad)
    return task, null, w, np.array(end)


def _single_frames(model: ArmModel, q: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return the joint axes z_i, points o_i (n, 3) and p_e (3,) (m) of one configuration.

    The frames of :func:`kinematics.frame_chain` composed as 4 x 4 matrices: a product of
    small matrices costs less here than the batched chain does for a batch of one.
    """
    constants = chain_constants(model)
    n = len(q)
    angles = q + constants.theta
    trig = np.ones((n, 3, 1))                                  # (cos, sin, 1) of the angles
    trig[:, 0, 0] = np.cos(angles)
    trig[:, 1, 0] = np.sin(angles)
    links = np.matmul(constants.basis, trig).reshape(n, 4, 4)  # A_i(q_i)
    poses = np.empty((n + 1, 4, 4))                            # T_0..T_n
    poses[0] = np.eye(4)
    for i in range(n):
        np.dot(poses[i], links[i], out=poses[i + 1])
    joints = poses[:-1] if constants.standard else poses[1:]
    end = poses[-1, :3, 3] + poses[-1, :3, :3] @ model.tool
    return joints[:, :3, 2], joints[:, :3, 3], end


def _later(n: int) -> np.ndarray:
    """Return the mask of the pairs (l, i) with i > l, shape (n, n, 1) (cached per n)."""
    if n not in _LATER:
        _LATER[n] = (np.arange(n)[:, None] < np.arange(n)[None, :])[:, :, None]
    return _LATER[n]


_LATER: dict = {}
_NEXT, _PREV = np.array([1, 2, 0]), np.array([2, 0, 1])


def rate_terms_single(model: ArmModel, q: np.ndarray, xd: np.ndarray, healthy: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.float64, np.ndarray] | None:
    """
    Evaluate the rate terms of one configuration with plain (n, 3) arrays.

    The textbook form, for the planner's tick: J^+ = J^T (J J^T)^-1 from the adjugate,
    dw/dq_i = w tr(J^+ dJ/dq_i) from the closed-form Jacobian derivative of :mod:`kinematics`.
    Locked joints enter as zero Jacobian columns, which leaves J J^T and J^+ those of the
    reduced Jacobian; their own entries are set to zero. The numbers agree with
    :func:`rate_terms_batch_last` to rounding (the operations differ in order).

    :param q: joint angles, shape (n,), rad.  :param xd: desired velocity, shape (3,), m/s.
    :param healthy: healthy-joint mask, shape (n,).
    :return: task (n,) rad/s, null (n,) m^3/rad, w m^3 and p_e (3,) m; None where det(J J^T)
        is not positive (the batched path then gives the nan results).
    """
    axes, origins, end = _single_frames(model, q)
    columns = cross(axes, end - origins) * healthy[:, None]       # j_l as rows, m/rad
    gram = columns.T @ columns                                     # J J^T, m^2/rad^2
    cofactors = cross(gram[_NEXT], gram[_PREV])                    # adj(J J^T), symmetric
    det = gram[0] @ cofactors[0]
    if not 0.0 < det < np.inf:
        return None
    rows = columns @ (cofactors / det)                             # rows of J^+, rad/m
    w = np.sqrt(det)
    # d j_l / d q_i at [l, i]: z_i x j_l for i <= l, z_l x j_i for i > l.
    products = cross(axes[None, :, :], columns[:, None, :])        # [l, i] = z_i x j_l
    derivative = np.where(_later(len(q)), products.transpose(1, 0, 2), products)
    gradient = w * np.einsum('la,lia->i', rows, derivative) * healthy
    null = gradient - rows @ (columns.T @ gradient)
    return rows @ xd, null, w, end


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
    single = None
    if q.ndim == 1 and xd.shape == (3,):
        single = rate_terms_single(model, q, xd, healthy)
        if single is not None:
            return RateTerms(*single)
    elif q.size == n and xd.size == 3:
        single = rate_terms_single(model, q.reshape(n), xd.reshape(3), healthy)
    if xd.shape[:-1] != shape and np.broadcast_shapes(shape, xd.shape[:-1]) != shape:
        # xd has more batch entries than q: only the task term takes the broadcast shape.
        wide = np.broadcast_shapes(shape, xd.shape[:-1])
        terms = rate_terms(model, q, np.zeros(3), healthy)
        return RateTerms(task=rate_terms(model, np.broadcast_to(q, wide + (n,)), xd,
                                         healthy).task,
                         null=terms.null, w=terms.w, position=terms.position)
    if single is not None:
        task, null, w, end = single
    else:
        velocity = xd[:, None] if xd.ndim == 1 else np.broadcast_to(
            xd, shape + (3,)).reshape(-1, 3).T
        task, null, w, end = rate_terms_batch_last(model, q.reshape(-1, n), velocity, healthy)
        task, null, end = (np.ascontiguousarray(v.T) for v in (task, null, end))
    return RateTerms(task=task.reshape(shape + (n,)), null=null.reshape(shape + (n,)),
                     w=np.reshape(w, shape) if shape else w[()],
                     position=end.reshape(shape + (3,)))
