"""
Compiled kernels of the compensated resolved-rate law, for planning a goal at run time.

The same numbers as :func:`resolved_rate.rate_terms` (to rounding: the operations are the
same, in another order), evaluated one configuration at a time in loops compiled by numba,
so that the sequential runs of a plan (240 steps for a 12 s path) cost microseconds per step
instead of the tens of microseconds the numpy calls cost. numba compiles the kernels on their
first call (about 3 s on this machine) and caches the machine code next to this file
(``cache=True``), so later processes load it in well under a second;
:func:`warm_up` does that ahead of the first goal. The kernels release the GIL
(``nogil=True``): a control loop in another thread keeps running while a goal is planned.

Per configuration (the link form A_i = C_i cos + S_i sin + K_i of :mod:`kinematics`):
the frames, the joint axes z_i and points o_i (of frame i-1 for standard DH, frame i
otherwise), the position Jacobian columns j_i = z_i x (p_e - o_i) (zero for locked joints),
J^+ = J^T (J J^T)^-1 from the adjugate, w = sqrt(det(J J^T)), and

    dw/dq_i = w (z_i . sum_{l >= i} j_l x r_l - j_i . sum_{l < i} z_l x r_l)

with r_l the rows of J^+ (the closed-form Jacobian derivative of :mod:`kinematics`), then
task = J^+ xd and null = (I - J^+ J) grad w. Where det(J J^T) is not positive, w, task and
null are nan, as in the numpy path.
"""

import time

from fault_tolerant_planner.core.arm_model import ArmModel, Convention
from fault_tolerant_planner.core.kinematics import chain_constants
from fault_tolerant_planner.core.link_table import LinkTable
import numpy as np

try:
    from numba import njit
    HAVE_NUMBA = True
except ImportError:                  # the numpy backend of :mod:`fast_sweep` still works
    HAVE_NUMBA = False

    def njit(*args, **kwargs):
        """Leave the function as it is (numba is not installed)."""
        return lambda function: function


def _array(values: np.ndarray, dtype=np.float64) -> np.ndarray:
    """Return ``values`` as a C-contiguous, writeable array (one compiled signature each)."""
    return np.require(values, dtype, ['C', 'W'])


def kernel_constants(model: ArmModel) -> tuple[np.ndarray, np.ndarray, bool, np.ndarray]:
    """
    Return the chain constants the kernels take: basis (n, 16, 3), theta (n,), standard, tool.

    :param model: the arm.
    :return: the link basis of :class:`kinematics.ChainConstants`, the offsets (rad), whether
        joint i turns about z_{i-1} (standard DH), the tool point (3,), m.
    """
    constants = chain_constants(model)
    tool = np.zeros(3) if constants.tool is None else np.array(constants.tool, dtype=float)
    return _array(constants.basis), _array(constants.theta), bool(constants.standard), tool


@njit(cache=True, nogil=True)
def _terms(basis, theta, standard, tool, q, xd, healthy, scratch, task, null):
    """Write task (n,) and null (n,) at q; return w (nan if singular) and p_e via scratch."""
    n = q.shape[0]
    frame = scratch[0]            # running 3 x 4 frame, rows 0..2
    nxt = scratch[1]
    axes = scratch[2:2 + n]        # (n, 4): z_i in columns 0..2
    origins = scratch[2 + n:2 + 2 * n]
    cols = scratch[2 + 2 * n:2 + 3 * n]
    rows = scratch[2 + 3 * n:2 + 4 * n]
    end = scratch[2 + 4 * n]
    for r in range(3):
        for c in range(4):
            frame[4 * r + c] = 1.0 if r == c else 0.0
    for i in range(n):
        if standard:
            for r in range(3):
                axes[i, r] = frame[4 * r + 2]
                origins[i, r] = frame[4 * r + 3]
        angle = theta[i] + q[i]
        cs, sn = np.cos(angle), np.sin(angle)
        for r in range(3):
            for c in range(4):
                total = 0.0
                for k in range(4):
                    entry = 4 * k + c
                    link = (basis[i, entry, 0] * cs + basis[i, entry, 1] * sn
                            + basis[i, entry, 2])
                    total += frame[4 * r + k] * link
                nxt[4 * r + c] = total
        for e in range(12):
            frame[e] = nxt[e]
        if not standard:
            for r in range(3):
                axes[i, r] = frame[4 * r + 2]
                origins[i, r] = frame[4 * r + 3]
    for r in range(3):
        end[r] = frame[4 * r + 3] + (frame[4 * r] * tool[0] + frame[4 * r + 1] * tool[1]
                                     + frame[4 * r + 2] * tool[2])
    g00 = g01 = g02 = g11 = g12 = g22 = 0.0
    for i in range(n):
        if healthy[i]:
            dx, dy, dz = end[0] - origins[i, 0], end[1] - origins[i, 1], end[2] - origins[i, 2]
            zx, zy, zz = axes[i, 0], axes[i, 1], axes[i, 2]
            cols[i, 0] = zy * dz - zz * dy
            cols[i, 1] = zz * dx - zx * dz
            cols[i, 2] = zx * dy - zy * dx
        else:
            cols[i, 0] = cols[i, 1] = cols[i, 2] = 0.0
        jx, jy, jz = cols[i, 0], cols[i, 1], cols[i, 2]
        g00 += jx * jx
        g01 += jx * jy
        g02 += jx * jz
        g11 += jy * jy
        g12 += jy * jz
        g22 += jz * jz
    c00 = g11 * g22 - g12 * g12
    c01 = g02 * g12 - g01 * g22
    c02 = g01 * g12 - g02 * g11
    c11 = g00 * g22 - g02 * g02
    c12 = g01 * g02 - g00 * g12
    c22 = g00 * g11 - g01 * g01
    det = g00 * c00 + g01 * c01 + g02 * c02
    if not (det > 0.0 and det < np.inf):
        for i in range(n):
            task[i] = np.nan
            null[i] = np.nan
        return np.nan
    c00 /= det
    c01 /= det
    c02 /= det
    c11 /= det
    c12 /= det
    c22 /= det
    w = np.sqrt(det)
    for i in range(n):
        jx, jy, jz = cols[i, 0], cols[i, 1], cols[i, 2]
        rows[i, 0] = c00 * jx + c01 * jy + c02 * jz
        rows[i, 1] = c01 * jx + c11 * jy + c12 * jz
        rows[i, 2] = c02 * jx + c12 * jy + c22 * jz
        task[i] = rows[i, 0] * xd[0] + rows[i, 1] * xd[1] + rows[i, 2] * xd[2]
    # Suffix sums U_i of j_l x r_l (l >= i), built from the end; prefix sums of z_l x r_l.
    ux = uy = uz = 0.0
    for i in range(n - 1, -1, -1):
        jx, jy, jz = cols[i, 0], cols[i, 1], cols[i, 2]
        rx, ry, rz = rows[i, 0], rows[i, 1], rows[i, 2]
        ux += jy * rz - jz * ry
        uy += jz * rx - jx * rz
        uz += jx * ry - jy * rx
        null[i] = axes[i, 0] * ux + axes[i, 1] * uy + axes[i, 2] * uz
    sx = sy = sz = 0.0
    for i in range(n):
        if healthy[i]:
            null[i] = w * (null[i] - (cols[i, 0] * sx + cols[i, 1] * sy + cols[i, 2] * sz))
        else:
            null[i] = 0.0
        zx, zy, zz = axes[i, 0], axes[i, 1], axes[i, 2]
        rx, ry, rz = rows[i, 0], rows[i, 1], rows[i, 2]
        sx += zy * rz - zz * ry
        sy += zz * rx - zx * rz
        sz += zx * ry - zy * rx
    gx = gy = gz = 0.0                      # J grad w
    for i in range(n):
        gx += cols[i, 0] * null[i]
        gy += cols[i, 1] * null[i]
        gz += cols[i, 2] * null[i]
    for i in range(n):
        null[i] -= rows[i, 0] * gx + rows[i, 1] * gy + rows[i, 2] * gz
    return w


@njit(cache=True, nogil=True)
def _free_runs(basis, theta, standard, tool, q0, velocity, c_table, dt, healthy, q_out,
               qd_out, position_out):
    """Lock-free runs of every row of c_table (eq. 18-19), as :func:`simulation.healthy_runs`."""
    batch, n1 = c_table.shape
    n = q0.shape[0]
    scratch = np.zeros((4 * n + 3, 12))
    task = np.empty(n)
    null = np.empty(n)
    q = np.empty(n)
    for b in range(batch):
        for i in range(n):
            q[i] = q0[i]
            q_out[b, 0, i] = q0[i]
            qd_out[b, 0, i] = 0.0
        for s in range(n1):
            _terms(basis, theta, standard, tool, q, velocity[s], healthy, scratch, task, null)
            end = scratch[2 + 4 * n]
            for r in range(3):
                position_out[b, s, r] = end[r]
            if s == n1 - 1:
                break
            for i in range(n):
                command = task[i] + c_table[b, s] * null[i]
                qd_out[b, s + 1, i] = command
                q[i] = q[i] + command * dt
                q_out[b, s + 1, i] = q[i]


@njit(cache=True, nogil=True)
def _lock_commands(basis, theta, standard, tool, q, velocity, c_table, healthy, first,
                   out):
    """First reduced command at each step f >= first of each run: out[b, f - first]."""
    batch, n1, n = q.shape
    scratch = np.zeros((4 * n + 3, 12))
    task = np.empty(n)
    null = np.empty(n)
    for b in range(batch):
        for f in range(first, n1):
            _terms(basis, theta, standard, tool, q[b, f], velocity[f], healthy, scratch, task,
                   null)
            for i in range(n):
                out[b, f - first, i] = task[i] + c_table[b, f] * null[i]


@njit(cache=True, nogil=True)
def _locked_sweep(basis, theta, standard, tool, q_free, velocity, desired, c, dt, healthy,
                  lock_command, max_deviation, max_speed, max_step, singular):
    """Continue a lock at every step f = 1..N to the end, as :func:`simulation.locked_runs`."""
    n1, n = q_free.shape
    scratch = np.zeros((4 * n + 3, 12))
    task = np.empty(n)
    null = np.empty(n)
    q = np.empty(n)
    previous = np.empty(n)
    for f in range(1, n1):
        row = f - 1
        for i in range(n):
            q[i] = q_free[f, i]
            max_speed[row, i] = 0.0
            max_step[row, i] = 0.0
        for r in range(3):
            max_deviation[row, r] = 0.0
        regular = True
        for s in range(f, n1):
            w = _terms(basis, theta, standard, tool, q, velocity[s], healthy, scratch, task,
                       null)
            if not np.isfinite(w):
                regular = False
            end = scratch[2 + 4 * n]
            for i in range(n):
                command = task[i] + c[s] * null[i]
                size = abs(command)
                if size > max_speed[row, i]:
                    max_speed[row, i] = size
                if s == f:
                    lock_command[row, i] = command
                else:
                    change = abs(command - previous[i])
                    if change > max_step[row, i]:
                        max_step[row, i] = change
                previous[i] = command
                q[i] = q[i] + command * dt
            if s > f:
                for r in range(3):
                    off = abs(end[r] - desired[s, r])
                    if off > max_deviation[row, r]:
                        max_deviation[row, r] = off
        singular[row] = not regular


def free_runs(model: ArmModel, velocity: np.ndarray, q0: np.ndarray, c_table: np.ndarray,
              dt: float, healthy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Run the task without a (further) lock for each row of ``c_table`` (eq. 18-19).

    :param velocity: xd_d(t_s), shape (N + 1, 3), m/s.
    :param q0: start configuration, shape (n,), rad.
    :param c_table: c(t_s) per run, shape (B, N + 1), rad^2/(m^3 s); column N must be 0.
    :param dt: control interval, s.
    :param healthy: healthy-joint mask, shape (n,).
    :return: q_s (B, N + 1, n) rad, qd_s (B, N + 1, n) rad/s with qd_0 = 0, and p_e(q_s)
        (B, N + 1, 3) m.
    """
    basis, theta, standard, tool = kernel_constants(model)
    batch, n1 = c_table.shape
    n = model.n_joints
    q, qd, position = np.empty((batch, n1, n)), np.empty((batch, n1, n)), np.empty(
        (batch, n1, 3))
    _free_runs(basis, theta, standard, tool, _array(q0), _array(velocity), _array(c_table),
               float(dt), _array(healthy, np.bool_), q, qd, position)
    return q, qd, position


def lock_commands(model: ArmModel, q: np.ndarray, velocity: np.ndarray, c_table: np.ndarray,
                  healthy: np.ndarray) -> np.ndarray:
    """
    Return the first command after a lock at every step f = 1..N of each run, (B, N, n).

    :param q: q_s of B runs, shape (B, N + 1, n), rad.
    :param velocity: xd_d(t_s), shape (N + 1, 3), m/s.
    :param c_table: c(t_s), shape (B, N + 1).
    :param healthy: healthy-joint mask after the lock, shape (n,).
    """
    basis, theta, standard, tool = kernel_constants(model)
    batch, n1, n = q.shape
    out = np.empty((batch, n1 - 1, n))
    _lock_commands(basis, theta, standard, tool, _array(q), _array(velocity), _array(c_table),
                   _array(healthy, np.bool_), 1, out)
    return out


def locked_sweep(model: ArmModel, q_free: np.ndarray, velocity: np.ndarray,
                 desired: np.ndarray, c: np.ndarray, dt: float, healthy: np.ndarray
                 ) -> tuple[np.ndarray, ...]:
    """
    Continue the lock-free run locked at every step f = 1..N to the end of the task.

    The figures of :func:`simulation.locked_runs` for the N lock steps of one run.

    :param q_free: q_s of the lock-free run, shape (N + 1, n), rad.
    :param desired: x_d(t_s), shape (N + 1, 3), m.
    :param c: c(t_s), shape (N + 1,), column N 0.
    :param healthy: healthy-joint mask after the lock, shape (n,).
    :return: lock command (N, n) rad/s, max deviation per axis after it (N, 3) m, max speed
        (N, n) rad/s, max step after the lock command (N, n) rad/s, singular (N,).
    """
    basis, theta, standard, tool = kernel_constants(model)
    n1, n = q_free.shape
    lock_command, max_speed, max_step = (np.empty((n1 - 1, n)) for _ in range(3))
    max_deviation, singular = np.empty((n1 - 1, 3)), np.empty(n1 - 1, dtype=np.bool_)
    _locked_sweep(basis, theta, standard, tool, _array(q_free), _array(velocity),
                  _array(desired), _array(c), float(dt), _array(healthy, np.bool_), lock_command,
                  max_deviation, max_speed, max_step, singular)
    return lock_command, max_deviation, max_speed, max_step, singular


def warm_up() -> float:
    """
    Compile (or load from the cache) every kernel on a small arm; return the time taken, s.

    Call it once at start so that the first goal does not pay the compile time.

    :raises ImportError: numba is not installed.
    """
    if not HAVE_NUMBA:
        raise ImportError('the compiled kernels need the numba package (pip install numba)')
    start = time.perf_counter()
    shift = np.eye(4)
    shift[0, 3] = 1.0
    links = LinkTable(before=np.broadcast_to(shift, (4, 4, 4)),
                      axes=np.tile([0.0, 0.0, 1.0], (4, 1)),
                      after=np.broadcast_to(np.eye(4), (4, 4, 4)))
    arm = ArmModel(name='warm_up', convention=Convention.URDF, joint_names=('a', 'b', 'c', 'd'),
                   links=links)
    velocity = np.zeros((3, 3))
    healthy = np.ones(4, dtype=bool)
    q, _, position = free_runs(arm, velocity, np.full(4, 0.3), np.zeros((1, 3)), 0.05,
                               healthy)
    lock_commands(arm, q, velocity, np.zeros((1, 3)), healthy)
    locked_sweep(arm, q[0], velocity, position[0], np.zeros(3), 0.05, healthy)
    return time.perf_counter() - start
