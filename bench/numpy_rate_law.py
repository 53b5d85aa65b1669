"""
The rate law and its runs as batched numpy, as the package computed them before its kernels.

The benchmarks' "before" column: the package's batched numpy path (batch on the last axis,
chunks of 512 configurations) and its plain-numpy single-configuration path for the tick,
which :mod:`fault_tolerant_planner.core.rate_kernel` replaced as the one implementation.
:func:`swapped_in` puts them into the package's modules for the length of a ``with`` block,
so the same pipeline (sampling, sweeps, fits, goal planning, the tick) runs on them. Not part
of the package; the tests check the package against independent computations, not this.
"""

from contextlib import contextmanager

from fault_tolerant_planner.core import (
    delayed_lock, direct_fit, feasibility, online_planner, sweep, trajectory, verification)
from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.kinematics import (
    chain_axes, chain_constants, frame_chain, workspace)
from fault_tolerant_planner.core.path import TaskPath
from fault_tolerant_planner.core.resolved_rate import RateTerms
from fault_tolerant_planner.core.simulation import HealthyRuns, LockedRuns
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


def _terms(model: ArmModel, q: np.ndarray, xd: np.ndarray, healthy: np.ndarray
           ) -> tuple[np.ndarray, ...]:
    """
    Evaluate the rate terms at q (shape (n, B), batch last) and xd (shape (3, B) or (3, 1)).

    :return: task and null (n, B), w (B,), p_e (3, B); the same numbers as
        :func:`resolved_rate.rate_terms`.
    """
    if q.shape[1] == 1:
        single = rate_terms_single(model, q[:, 0], xd[:, 0], healthy)
        if single is not None:
            task, null, w, end = single
            return task[:, None], null[:, None], np.array([w]), end[:, None]
    return rate_terms_batch_last(model, q.T, xd, healthy)


def healthy_runs(model: ArmModel, path: TaskPath, q0: np.ndarray, c_table: np.ndarray,
                 *, last_step: int | None = None) -> HealthyRuns:
    """
    Run the task with every joint healthy.

    :param q0: start configuration, shape (n,) or (B, n), rad.
    :param c_table: coefficient per step, shape (B, N + 1) (see :func:`constant_table`).
    :param last_step: stop once q_{last_step} is reached (default N); arrays then have
        last_step + 1 rows.
    """
    batch = c_table.shape[0]
    n1 = path.n_steps + 1 if last_step is None else last_step + 1
    n = model.n_joints
    healthy = np.ones(n, dtype=bool)
    q = np.empty((batch, n1, n))
    qd = np.zeros((batch, n1, n))
    position = np.empty((batch, n1, 3))
    q[:, 0] = q0
    current = np.array(q[:, 0].T)                       # q_s, batch last (n, B)
    velocity = np.array(path.velocity.T)                # (3, N + 1)
    c_columns = np.array(c_table.T)                     # (N + 1, B)
    for s in range(n1 - 1):
        task, null, _, end = _terms(model, current, velocity[:, s:s + 1], healthy)
        position[:, s] = end.T
        command = task + c_columns[s] * null
        qd[:, s + 1] = command.T
        current = current + command * path.dt
        q[:, s + 1] = current.T
    position[:, -1] = _terms(model, current, velocity[:, n1 - 1:n1], healthy)[3].T
    return HealthyRuns(q=q, qd=qd, deviation=position - path.position[:n1])


def locked_runs(model: ArmModel, path: TaskPath, q_lock: np.ndarray, lock_step: np.ndarray,
                healthy: np.ndarray, c_table: np.ndarray, *, record: bool = False
                ) -> LockedRuns:
    """
    Continue runs with the reduced Jacobian from their lock steps to the end.

    Runs are processed in order of lock step, so at loop iteration j only those with
    f + j <= N are evaluated (a prefix of the sorted batch).

    :param q_lock: configuration at the lock, q_f, shape (B, n), rad.
    :param lock_step: f per run, shape (B,), 0 <= f <= N.
    :param healthy: healthy-joint mask after the lock, shape (n,).
    :param c_table: coefficient per step, shape (B, N + 1).
    :param record: keep the full q and qd histories.
    """
    n_steps = path.n_steps
    lock_step = np.asarray(lock_step, dtype=int)
    healthy = np.asarray(healthy, dtype=bool)
    batch, n = q_lock.shape
    order = np.argsort(lock_step, kind='stable')
    start = lock_step[order]
    # State with the batch last, (n, B); runs sorted by lock step, so the active ones are a
    # prefix.
    q = np.array(q_lock[order], dtype=float).T.copy()
    rows = np.arange(batch)
    c_flat = np.ascontiguousarray(c_table[order]).ravel()
    c_base = rows * c_table.shape[1] + start
    velocity, target = np.array(path.velocity.T), np.array(path.position.T)   # (3, N + 1)
    lock_command = np.empty((n, batch))
    max_dev = np.zeros((3, batch))
    max_speed = np.zeros((n, batch))
    max_step = np.zeros((n, batch))
    regular = np.ones(batch, dtype=bool)
    previous = None
    history_qd = np.full((batch, n_steps + 2, n), np.nan) if record else None
    history_q = np.full((batch, n_steps + 1, n), np.nan) if record else None
    if record:
        history_q[rows, start] = q.T
    iterations = n_steps - int(start.min()) + 1 if batch else 0
    counts = np.searchsorted(start, n_steps - np.arange(iterations), side='right').tolist()
    for j, active in enumerate(counts):
        s = start[:active] + j
        task, null, w, end = _terms(model, q[:, :active], velocity.take(s, axis=1), healthy)
        cmd = task + c_flat.take(c_base[:active] + j) * null                 # (n, active)
        regular[:active] &= np.isfinite(w)
        speed = max_speed[:, :active]
        np.fmax(speed, np.abs(cmd), out=speed)
        if j == 0:
            lock_command[:] = cmd
        else:
            change = max_step[:, :active]
            np.fmax(change, np.abs(cmd - previous[:, :active]), out=change)
            deviation = max_dev[:, :active]
            np.fmax(deviation, np.abs(end - target.take(s, axis=1)), out=deviation)
        previous = cmd
        if record:
            history_qd[rows[:active], s + 1] = cmd.T
        q[:, :active] += cmd * path.dt
        if record:
            more = s < n_steps
            history_q[rows[:active][more], s[more] + 1] = q[:, :active][:, more].T
    inverse = np.empty_like(order)
    inverse[order] = rows
    return LockedRuns(
        lock_command=lock_command.T[inverse], max_deviation=max_dev.T[inverse],
        max_speed=max_speed.T[inverse], max_step=max_step.T[inverse],
        singular=~regular[inverse],
        qd=None if history_qd is None else history_qd[inverse],
        q=None if history_q is None else history_q[inverse])


_REPLACED = {'rate_terms': rate_terms, 'healthy_runs': healthy_runs, 'locked_runs': locked_runs}


@contextmanager
def swapped_in():
    """Run the package's pipeline on the numpy path inside the ``with`` block."""
    saved = []
    for module in (delayed_lock, direct_fit, feasibility, online_planner, sweep, trajectory,
                   verification):
        for name, function in _REPLACED.items():
            if hasattr(module, name):
                saved.append((module, name, getattr(module, name)))
                setattr(module, name, function)
    try:
        yield
    finally:
        for module, name, function in saved:
            setattr(module, name, function)
