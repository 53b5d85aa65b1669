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
(configuration, lock step) pairs at once. Both are the compiled loops of :mod:`rate_kernel`.
"""

from dataclasses import dataclass

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.path import TaskPath
from fault_tolerant_planner.core.rate_kernel import healthy_runs_kernel, locked_runs_kernel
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
    starts = np.broadcast_to(np.asarray(q0, dtype=float), (batch, model.n_joints))
    q, qd, position = healthy_runs_kernel(model, path.velocity, starts, c_table, path.dt, n1)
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

    :param q_lock: configuration at the lock, q_f, shape (B, n), rad.
    :param lock_step: f per run, shape (B,), 0 <= f <= N.
    :param healthy: healthy-joint mask after the lock, shape (n,).
    :param c_table: coefficient per step, shape (B, N + 1).
    :param record: keep the full q and qd histories.
    """
    lock_command, max_deviation, max_speed, max_step, singular, qd, q = locked_runs_kernel(
        model, q_lock, lock_step, c_table, path.velocity, path.position, path.dt,
        np.asarray(healthy, dtype=bool), record)
    return LockedRuns(lock_command=lock_command, max_deviation=max_deviation,
                      max_speed=max_speed, max_step=max_step, singular=singular,
                      qd=qd if record else None, q=q if record else None)
