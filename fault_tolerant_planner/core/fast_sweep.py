"""
Lock-free runs, lock commands and lock sweeps for goal planning, on either backend.

:func:`free_run` is :func:`simulation.healthy_runs` for one or more c(t) tables,
:func:`lock_commands_of_run` the first reduced command at every step of such runs, and
:func:`sweep_of_run` is :func:`sweep.lock_sweep` continued from a given lock-free run; the
:class:`sweep.SweepResult` it gives is the same (to rounding), so the checks of
:func:`verification.check_coefficient` apply to it unchanged.

Backends: ``'numba'`` (the compiled kernels of :mod:`rate_kernel`, the default when numba is
installed) and ``'numpy'`` (the package's batched numpy functions: :mod:`simulation`,
:func:`resolved_rate.rate_terms`): the same numbers, a goal on the 4.3 path planned in about
0.32 s instead of 0.055 s (``bench/bench_goal_planning.py``), over the 0.2 s target.
"""

from dataclasses import dataclass

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.joint_lock import healthy_mask
from fault_tolerant_planner.core.path import TaskPath
from fault_tolerant_planner.core.rate_kernel import (
    free_runs, HAVE_NUMBA, lock_commands, locked_sweep)
from fault_tolerant_planner.core.resolved_rate import rate_terms
from fault_tolerant_planner.core.simulation import healthy_runs, HealthyRuns, locked_runs
from fault_tolerant_planner.core.sweep import SweepResult
import numpy as np

BACKENDS = ('numba', 'numpy')
DEFAULT_BACKEND = 'numba' if HAVE_NUMBA else 'numpy'


@dataclass(frozen=True)
class FreeRun(HealthyRuns):
    """
    B lock-free runs of the whole task (:class:`~.simulation.HealthyRuns`) with their c.

    :ivar c: c(t_s) per run, shape (B, N + 1), rad^2/(m^3 s); column N is 0.
    """

    c: np.ndarray

    def row(self, b: int) -> 'FreeRun':
        """Return run ``b`` alone, as a batch of one."""
        return FreeRun(c=self.c[b:b + 1], q=self.q[b:b + 1], qd=self.qd[b:b + 1],
                       deviation=self.deviation[b:b + 1])


def _check_backend(backend: str) -> None:
    """Raise ValueError for an unknown backend, or numba asked for without numba."""
    if backend not in BACKENDS:
        raise ValueError(f'backend must be one of {BACKENDS}, got {backend!r}')
    if backend == 'numba' and not HAVE_NUMBA:
        raise ValueError("backend 'numba' needs the numba package (pip install numba)")


def coefficient_table(c_table: np.ndarray) -> np.ndarray:
    """Return c(t_s) tables with the hold column N set to 0, shape (B, N + 1)."""
    table = np.array(np.atleast_2d(c_table), dtype=float)
    table[:, -1] = 0.0
    return table


def free_run(model: ArmModel, path: TaskPath, q0: np.ndarray, c_table: np.ndarray, *,
             backend: str = DEFAULT_BACKEND) -> FreeRun:
    """
    Run the task lock-free with every row of ``c_table`` (eq. 18-19).

    :param q0: start configuration, shape (n,), rad.
    :param c_table: c(t_s), shape (N + 1,) or (B, N + 1), rad^2/(m^3 s).
    :param backend: ``'numba'`` or ``'numpy'``.
    """
    _check_backend(backend)
    table = coefficient_table(c_table)
    if backend == 'numpy':
        run = healthy_runs(model, path, q0, table)
        return FreeRun(c=table, q=run.q, qd=run.qd, deviation=run.deviation)
    q, qd, position = free_runs(model, path.velocity, q0, table, path.dt,
                                np.ones(model.n_joints, dtype=bool))
    return FreeRun(c=table, q=q, qd=qd, deviation=position - path.position)


def lock_commands_of_run(model: ArmModel, path: TaskPath, run: FreeRun,
                         locked: tuple[int, ...], *, backend: str = DEFAULT_BACKEND
                         ) -> np.ndarray:
    """
    Return the first reduced command after a lock at every step f = 1..N, (B, N, n), rad/s.

    The command computed at q_f with c(t_f) on the Jacobian without the ``locked`` columns
    (eq. 29): the lock command ~qd_{f+1} of eq. (14).
    """
    _check_backend(backend)
    healthy = healthy_mask(model.n_joints, locked)
    if backend == 'numpy':
        terms = rate_terms(model, run.q[:, 1:], path.velocity[None, 1:], healthy)
        return terms.command(run.c[:, 1:])
    return lock_commands(model, run.q, path.velocity, run.c, healthy)


def sweep_of_run(model: ArmModel, path: TaskPath, run: FreeRun, locked: tuple[int, ...],
                 row: int = 0, *, backend: str = DEFAULT_BACKEND) -> SweepResult:
    """
    Lock ``locked`` at every step 1..N of lock-free run ``row``: :func:`sweep.lock_sweep`.

    :param run: the lock-free run(s) of the c(t) to sweep.
    :param locked: indices of the joints that lock together.
    :param backend: ``'numba'`` or ``'numpy'``.
    """
    _check_backend(backend)
    steps = np.arange(1, path.n_steps + 1)
    q, qd, deviation, c = run.q[row], run.qd[row], run.deviation[row], run.c[row]
    healthy = healthy_mask(model.n_joints, locked)
    if backend == 'numpy':
        cont = locked_runs(model, path, q[steps], steps, healthy,
                           np.repeat(c[None], len(steps), 0))
        lock_command, max_deviation, max_speed, max_step, singular = (
            cont.lock_command, cont.max_deviation, cont.max_speed, cont.max_step,
            cont.singular)
    else:
        lock_command, max_deviation, max_speed, max_step, singular = locked_sweep(
            model, q, path.velocity, path.position, c, path.dt, healthy)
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
