"""
The compensated resolved-rate law and the runs built on it, compiled by numba.

This is the one implementation of the rate law (eq. 16-18, 29) in the package: the planner's
tick, the offline search, the sweeps and goal planning all evaluate it here, one
configuration at a time in loops compiled by numba. Per configuration (the link form
A_i = C_i cos + S_i sin + K_i of :mod:`kinematics`): the frames, the joint axes z_i and
points o_i (of frame i-1 for standard DH, frame i otherwise), the position Jacobian columns
j_i = z_i x (p_e - o_i) (zero for locked joints), J^+ = J^T (J J^T)^-1 from the adjugate,
w = sqrt(det(J J^T)), and

    dw/dq_i = w (z_i . sum_{l >= i} j_l x r_l - j_i . sum_{l < i} z_l x r_l)

with r_l the rows of J^+ (the closed-form Jacobian derivative of :mod:`kinematics`:
dw/dq_i = w tr(J^+ dJ/dq_i), eq. 21-25), then task = J^+ xd and null = (I - J^+ J) grad w.
Where det(J J^T) is not positive, w, task and null are nan.

The runs (eq. 18-19) are sequential in time and independent across runs, so each is one
compiled loop: :func:`healthy_runs_kernel` (lock-free runs of a batch of c tables) and
:func:`locked_runs_kernel` (runs continued with the reduced Jacobian from their lock steps).
The numbers do not depend on the batch a run is evaluated in.

numba compiles the kernels on their first call (a few seconds) and caches the machine code
(``cache=True``), so later processes load it in well under a second; :func:`warm_up` does
that ahead of the first tick or goal. The kernels release the GIL (``nogil=True``): a control
loop in another thread keeps running while a goal is planned. Checked against independent
computations (numpy's pseudoinverse, finite differences of w, J (I - J^+ J) = 0, plain loops
of :mod:`trajectory`) in the tests, not against a second implementation.
"""

import time

from fault_tolerant_planner.core.arm_model import ArmModel, Convention
from fault_tolerant_planner.core.kinematics import chain_constants
from fault_tolerant_planner.core.link_table import LinkTable
from numba import njit
import numpy as np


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
def _terms(basis, theta, standard, tool, q, xd, healthy, scratch, task, null, end):
    """Write task (n,), null (n,) and p_e (3,) at q; return w (nan if singular)."""
    n = q.shape[0]
    frame = scratch[0]            # running 3 x 4 frame, rows 0..2
    nxt = scratch[1]
    axes = scratch[2:2 + n]        # (n, 12): z_i in columns 0..2
    origins = scratch[2 + n:2 + 2 * n]
    cols = scratch[2 + 2 * n:2 + 3 * n]
    rows = scratch[2 + 3 * n:2 + 4 * n]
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
def _rate_terms(basis, theta, standard, tool, q, xd, healthy, task, null, w, end):
    """Evaluate :func:`_terms` at every row of q (B, n) with xd (B, 3)."""
    n = q.shape[1]
    scratch = np.zeros((4 * n + 2, 12))
    for b in range(q.shape[0]):
        w[b] = _terms(basis, theta, standard, tool, q[b], xd[b], healthy, scratch, task[b],
                      null[b], end[b])


@njit(cache=True, nogil=True)
def _healthy_runs(basis, theta, standard, tool, q0, velocity, c_table, dt, q_out, qd_out,
                  position_out):
    """Lock-free runs of every row of c_table (eq. 18-19) into q, qd and p_e (B, S, .)."""
    batch, steps, n = q_out.shape
    scratch = np.zeros((4 * n + 2, 12))
    healthy = np.ones(n, dtype=np.bool_)
    task = np.empty(n)
    null = np.empty(n)
    q = np.empty(n)
    for b in range(batch):
        for i in range(n):
            q[i] = q0[b, i]
            q_out[b, 0, i] = q[i]
            qd_out[b, 0, i] = 0.0
        for s in range(steps):
            _terms(basis, theta, standard, tool, q, velocity[s], healthy, scratch, task, null,
                   position_out[b, s])
            if s == steps - 1:
                break
            for i in range(n):
                command = task[i] + c_table[b, s] * null[i]
                qd_out[b, s + 1, i] = command
                q[i] = q[i] + command * dt
                q_out[b, s + 1, i] = q[i]


@njit(cache=True, nogil=True)
def _locked_runs(basis, theta, standard, tool, q_lock, lock_step, c_table, velocity, target,
                 dt, healthy, record, lock_command, max_deviation, max_speed, max_step,
                 singular, history_qd, history_q):
    """Continue each run from q_lock at its lock step f to step N with the reduced Jacobian."""
    batch, n = q_lock.shape
    last = velocity.shape[0] - 1
    scratch = np.zeros((4 * n + 2, 12))
    task = np.empty(n)
    null = np.empty(n)
    end = np.empty(3)
    q = np.empty(n)
    previous = np.empty(n)
    for b in range(batch):
        f = lock_step[b]
        for i in range(n):
            q[i] = q_lock[b, i]
            max_speed[b, i] = 0.0
            max_step[b, i] = 0.0
            if record:
                history_q[b, f, i] = q[i]
        for r in range(3):
            max_deviation[b, r] = 0.0
        regular = True
        for s in range(f, last + 1):
            w = _terms(basis, theta, standard, tool, q, velocity[s], healthy, scratch, task,
                       null, end)
            if not np.isfinite(w):
                regular = False
            for i in range(n):
                command = task[i] + c_table[b, s] * null[i]
                size = abs(command)
                if size > max_speed[b, i]:
                    max_speed[b, i] = size
                if s == f:
                    lock_command[b, i] = command
                else:
                    change = abs(command - previous[i])
                    if change > max_step[b, i]:
                        max_step[b, i] = change
                previous[i] = command
                q[i] = q[i] + command * dt
                if record:
                    history_qd[b, s + 1, i] = command
                    if s < last:
                        history_q[b, s + 1, i] = q[i]
            if s > f:
                for r in range(3):
                    off = abs(end[r] - target[s, r])
                    if off > max_deviation[b, r]:
                        max_deviation[b, r] = off
        singular[b] = not regular


def _require(condition: bool, what: str) -> None:
    """Raise ValueError naming ``what`` unless ``condition``: the kernels check no bounds."""
    if not condition:
        raise ValueError(f'rate kernel: {what}')


def rate_terms_kernel(model: ArmModel, q: np.ndarray, xd: np.ndarray, healthy: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """
    Evaluate the rate terms at B configurations.

    :param q: joint angles, shape (B, n), rad.  :param xd: desired velocity, shape (B, 3), m/s.
    :param healthy: healthy-joint mask, shape (n,).
    :return: task (B, n) rad/s, null (B, n) m^3/rad, w (B,) m^3 and p_e (B, 3) m.
    """
    basis, theta, standard, tool = kernel_constants(model)
    batch, n = q.shape
    _require(n == model.n_joints and xd.shape == (batch, 3) and healthy.shape == (n,),
             f'q {q.shape}, xd {xd.shape} and mask {healthy.shape} do not fit {n} joints')
    task, null = np.empty((batch, n)), np.empty((batch, n))
    w, end = np.empty(batch), np.empty((batch, 3))
    _rate_terms(basis, theta, standard, tool, _array(q), _array(xd), _array(healthy, np.bool_),
                task, null, w, end)
    return task, null, w, end


def healthy_runs_kernel(model: ArmModel, velocity: np.ndarray, q0: np.ndarray,
                        c_table: np.ndarray, dt: float, steps: int
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Run the task lock-free for each row of ``c_table`` (eq. 18-19), ``steps`` steps s = 0...

    :param velocity: xd_d(t_s), shape (>= steps, 3), m/s.
    :param q0: start configuration of each run, shape (B, n), rad.
    :param c_table: c(t_s) per run, shape (B, >= steps), rad^2/(m^3 s).
    :param dt: control interval, s.
    :return: q_s (B, steps, n) rad, qd_s (B, steps, n) rad/s with qd_0 = 0, and p_e(q_s)
        (B, steps, 3) m.
    """
    basis, theta, standard, tool = kernel_constants(model)
    batch, n = c_table.shape[0], model.n_joints
    _require(np.shape(q0) == (batch, n) and c_table.shape[1] >= steps >= 1
             and velocity.shape[0] >= steps and velocity.shape[1:] == (3,),
             f'q0 {np.shape(q0)}, c table {c_table.shape} and velocity {velocity.shape} do '
             f'not fit {batch} runs of {steps} steps of {n} joints')
    q, qd, position = (np.empty((batch, steps, size)) for size in (n, n, 3))
    _healthy_runs(basis, theta, standard, tool, _array(q0), _array(velocity), _array(c_table),
                  float(dt), q, qd, position)
    return q, qd, position


def locked_runs_kernel(model: ArmModel, q_lock: np.ndarray, lock_step: np.ndarray,
                       c_table: np.ndarray, velocity: np.ndarray, target: np.ndarray,
                       dt: float, healthy: np.ndarray, record: bool
                       ) -> tuple[np.ndarray, ...]:
    """
    Continue B runs with the reduced Jacobian from their lock steps f to step N.

    :param q_lock: q_f per run, shape (B, n), rad.  :param lock_step: f per run, shape (B,).
    :param c_table: c(t_s) per run, shape (B, N + 1).  :param velocity: xd_d (N + 1, 3), m/s.
    :param target: x_d(t_s), shape (N + 1, 3), m.  :param healthy: mask after the lock, (n,).
    :param record: keep the q and qd histories.
    :return: lock command (B, n) rad/s, max deviation per axis after it (B, 3) m, max speed
        (B, n) rad/s, max step after the lock command (B, n) rad/s, singular (B,), and the
        histories qd (B, N + 2, n) and q (B, N + 1, n) (nan before f; empty unless recorded).
    """
    basis, theta, standard, tool = kernel_constants(model)
    batch, n = q_lock.shape
    steps = velocity.shape[0]
    _require(n == model.n_joints and np.shape(lock_step) == (batch,)
             and c_table.shape == (batch, steps) and target.shape == (steps, 3)
             and velocity.shape == (steps, 3) and healthy.shape == (n,),
             f'q_lock {q_lock.shape}, lock steps {np.shape(lock_step)}, c table '
             f'{c_table.shape} and path {velocity.shape} do not fit')
    _require(batch == 0 or 0 <= np.min(lock_step) <= np.max(lock_step) < steps,
             f'lock steps must lie in [0, {steps - 1}]')
    lock_command, max_speed, max_step = (np.empty((batch, n)) for _ in range(3))
    max_deviation, singular = np.empty((batch, 3)), np.empty(batch, dtype=np.bool_)
    rows = batch if record else 0
    history_qd = np.full((rows, steps + 1, n), np.nan)
    history_q = np.full((rows, steps, n), np.nan)
    _locked_runs(basis, theta, standard, tool, _array(q_lock), _array(lock_step, np.int64),
                 _array(c_table), _array(velocity), _array(target), float(dt),
                 _array(healthy, np.bool_), bool(record), lock_command, max_deviation,
                 max_speed, max_step, singular, history_qd, history_q)
    return lock_command, max_deviation, max_speed, max_step, singular, history_qd, history_q


def warm_up() -> float:
    """
    Compile (or load from the cache) every kernel on a small arm; return the time taken, s.

    Call it once at start so that the first tick or goal does not pay the compile time.
    """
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
    rate_terms_kernel(arm, np.full((1, 4), 0.3), np.zeros((1, 3)), healthy)
    q, _, position = healthy_runs_kernel(arm, velocity, np.full((1, 4), 0.3), np.zeros((1, 3)),
                                         0.05, 3)
    locked_runs_kernel(arm, q[:, 1], np.array([1]), np.zeros((1, 3)), velocity, position[0],
                       0.05, healthy, True)
    return time.perf_counter() - start
