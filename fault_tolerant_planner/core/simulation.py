"""
Open-loop resolved-rate runs with Euler integration (eq. 18, 19, 29), batched.

Step s is at t_s = s dt, s = 0..N. The command computed from the configuration q_s is the
joint velocity of the next interval (eq. 18 writes it qd(t + dt)):

    qd_{s+1} = J^+(q_s) xd_d(t_s) + c(t_s) (I - J^+ J)(q_s) grad w(q_s),
    q_{s+1}  = q_s + qd_{s+1} dt                                         (eq. 19)

with qd_0 = 0 (start at rest). A lock at step f (t_f = f dt) switches to the reduced Jacobian
from the command computed at q_f on; that first reduced command qd_{f+1} is the *lock command*
and the velocity jump of eq. (14)/(28) is

    Delta qd(t_f) = ~qd_{f+1} - qd_f        (~ : zero-padded over the locked joint, eq. 13).

Read this way Table 1 reproduces Table 3's "before" column. At s = N the task is over and the
command is the hold, zero. Constant c makes the pre-lock part independent of t_f, so one
:func:`healthy_runs` serves every lock step; :func:`locked_runs` then continues any number of
(configuration, lock step) pairs at once.
"""

from dataclasses import dataclass

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.path import TaskPath
from fault_tolerant_planner.core.resolved_rate import (
    rate_terms_batch_last, rate_terms_single)
import numpy as np


def constant_table(c: np.ndarray | float, path: TaskPath) -> np.ndarray:
    """
    Per-step coefficients of B constant-c runs, shape (B, N + 1), rad^2/(m^3 s).

    :param c: one constant per run, shape (B,) or scalar. Column N (the hold) is 0.
    """
    values = np.atleast_1d(np.asarray(c, dtype=float))
    table = np.repeat(values[:, None], path.n_steps + 1, axis=1)
    table[:, -1] = 0.0
    return table


def function_table(c_table: np.ndarray, path: TaskPath) -> np.ndarray:
    """
    Per-step coefficients of one run with c = c(t_s), shape (1, N + 1); column N is 0.

    :param c_table: c(t_s) for s = 0..N, shape (N + 1,), rad^2/(m^3 s).
    """
    values = np.asarray(c_table, dtype=float)
    if values.shape != (path.n_steps + 1,):
        raise ValueError(f'c(t) table must have shape ({path.n_steps + 1},), got {values.shape}')
    table = values[None].copy()
    table[:, -1] = 0.0
    return table


@dataclass(frozen=True)
class HealthyRuns:
    """
    B lock-free runs of the whole task.

    :ivar q: q_s, shape (B, N + 1, n), rad.
    :ivar qd: qd_s, shape (B, N + 1, n), rad/s; qd_0 = 0.
    :ivar deviation: p_e(q_s) - x_d(t_s), shape (B, N + 1, 3), m (eq. 11).
    """

    q: np.ndarray
    qd: np.ndarray
    deviation: np.ndarray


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


@dataclass(frozen=True)
class LockedRuns:
    """
    B runs continued from a lock step to the end of the task.

    :ivar lock_command: first reduced command ~qd_{f+1}, shape (B, n), rad/s.
    :ivar max_deviation: max_s |p_e(q_s) - x_d(t_s)| per axis over s = f+1..N, shape (B, 3), m.
    :ivar max_speed: max |qd| per joint over the lock command and those after it, shape
        (B, n), rad/s.
    :ivar max_step: max |qd_{s+1} - qd_s| per joint after the lock command, shape (B, n),
        rad/s (divide by dt for the acceleration of eq. 12).
    :ivar singular: the reduced Jacobian became singular, shape (B,).
    :ivar qd: full command history qd_{f+1..N+1} placed at indices f+1..N+1 of an array of
        shape (B, N + 2, n) (rows before f+1 are nan), or None unless recorded.
    :ivar q: likewise q_{f..N}, shape (B, N + 1, n), or None.
    """

    lock_command: np.ndarray
    max_deviation: np.ndarray
    max_speed: np.ndarray
    max_step: np.ndarray
    singular: np.ndarray
    qd: np.ndarray | None = None
    q: np.ndarray | None = None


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
