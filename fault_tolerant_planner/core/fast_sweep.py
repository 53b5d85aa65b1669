"""
Lock-free runs and lock sweeps on the compiled kernels, as :mod:`sweep` computes them.

:func:`free_run` is :func:`simulation.healthy_runs` for one or more c(t) tables and
:func:`sweep_of_run` is :func:`sweep.lock_sweep` continued from a given lock-free run; the
:class:`sweep.SweepResult` they give is the same (to rounding), so the checks of
:func:`verification.check_coefficient` apply to it unchanged.
"""

from dataclasses import dataclass

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.joint_lock import healthy_mask
from fault_tolerant_planner.core.path import TaskPath
from fault_tolerant_planner.core.rate_kernel import free_runs, locked_sweep
from fault_tolerant_planner.core.sweep import SweepResult
import numpy as np


@dataclass(frozen=True)
class FreeRun:
    """
    B lock-free runs of the whole task.

    :ivar c: c(t_s) per run, shape (B, N + 1), rad^2/(m^3 s); column N is 0.
    :ivar q: q_s, shape (B, N + 1, n), rad.
    :ivar qd: qd_s, shape (B, N + 1, n), rad/s; qd_0 = 0.
    :ivar deviation: p_e(q_s) - x_d(t_s), shape (B, N + 1, 3), m (eq. 11).
    """

    c: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    deviation: np.ndarray


def coefficient_table(c_of_t: np.ndarray) -> np.ndarray:
    """Return c(t_s) tables with the hold column N set to 0, shape (B, N + 1)."""
    table = np.array(np.atleast_2d(c_of_t), dtype=float)
    table[:, -1] = 0.0
    return table


def free_run(model: ArmModel, path: TaskPath, q0: np.ndarray, c_of_t: np.ndarray) -> FreeRun:
    """
    Run the task lock-free with every row of ``c_of_t`` (eq. 18-19).

    :param q0: start configuration, shape (n,), rad.
    :param c_of_t: c(t_s), shape (N + 1,) or (B, N + 1), rad^2/(m^3 s).
    """
    table = coefficient_table(c_of_t)
    q, qd, position = free_runs(model, path.velocity, q0, table, path.dt,
                                np.ones(model.n_joints, dtype=bool))
    return FreeRun(c=table, q=q, qd=qd, deviation=position - path.position)


def sweep_of_run(model: ArmModel, path: TaskPath, run: FreeRun, locked: tuple[int, ...],
                 row: int = 0) -> SweepResult:
    """
    Lock ``locked`` at every step 1..N of lock-free run ``row``: :func:`sweep.lock_sweep`.

    :param run: the lock-free run(s) of the c(t) to sweep.
    :param locked: indices of the joints that lock together.
    """
    steps = np.arange(1, path.n_steps + 1)
    q, qd, deviation, c = run.q[row], run.qd[row], run.deviation[row], run.c[row]
    lock_command, max_deviation, max_speed, max_step, singular = locked_sweep(
        model, q, path.velocity, path.position, c, path.dt,
        healthy_mask(model.n_joints, locked))
    jump = lock_command - qd[steps]
    prefix = np.maximum.accumulate(np.abs(deviation), axis=0)[steps]
    held = np.vstack([qd, np.zeros((1, model.n_joints))])
    return SweepResult(times=path.times[steps], jump=jump,
                       jump_norm=np.linalg.norm(jump, axis=1),
                       max_deviation=np.maximum(prefix, max_deviation),
                       healthy_max_step=float(np.linalg.norm(np.diff(held, axis=0),
                                                             axis=1).max()),
                       dt=path.dt, c=c.copy(), healthy_qd=held, healthy_deviation=deviation,
                       max_speed=max_speed, max_step=max_step, singular=singular)
