"""
Verification sweep (Section 4.4): a lock at every control interval with a given c_k(t).

With c depending on t only, the lock-free run is the same for every lock time, so one run and
one batched continuation of all N lock steps give every jump. :func:`free_run` makes the
lock-free runs of one or more c(t) tables, :func:`lock_commands_of_run` the first reduced
command at every step of such runs (the jumps alone, for fitting), and :func:`sweep_of_run`
the whole :class:`SweepResult` of a lock at every step of a given run, which
:func:`verification.check_coefficient` checks; :func:`lock_sweep` is both from a c(t) table.
"""

from dataclasses import dataclass

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.joint_lock import healthy_mask
from fault_tolerant_planner.core.path import TaskPath
from fault_tolerant_planner.core.resolved_rate import rate_terms
from fault_tolerant_planner.core.simulation import (
    function_table, healthy_runs, HealthyRuns, locked_runs)
import numpy as np


@dataclass(frozen=True)
class SweepResult:
    """
    Jumps of a lock at each step f = 1..N.

    :ivar times: t_f, shape (N,), s.
    :ivar jump: ~qd_{f+1} - qd_f, shape (N, n), rad/s.
    :ivar jump_norm: shape (N,), rad/s.
    :ivar max_deviation: max |p_e - x_d| per axis over the task, per lock time, shape (N, 3), m.
    :ivar healthy_max_step: max_s ||qd_{s+1} - qd_s|| of the lock-free run, rad/s (eq. 27).
    :ivar dt: control interval, s.
    :ivar c: the coefficient used at each step, shape (N + 1,), rad^2/(m^3 s).
    :ivar healthy_qd: qd_s of the lock-free run, s = 0..N + 1 (qd_{N+1} the hold, zero),
        shape (N + 2, n), rad/s.
    :ivar healthy_deviation: p_e - x_d of the lock-free run, shape (N + 1, 3), m.
    :ivar max_speed: per lock time, max |qd| per joint over the lock command and the commands
        after it, shape (N, n), rad/s.
    :ivar max_step: per lock time, max |qd_{s+1} - qd_s| per joint after the lock command,
        shape (N, n), rad/s (the step at the lock itself is ``jump``).
    :ivar singular: per lock time, the reduced Jacobian became singular, shape (N,).
    """

    times: np.ndarray
    jump: np.ndarray
    jump_norm: np.ndarray
    max_deviation: np.ndarray
    healthy_max_step: float
    dt: float
    c: np.ndarray
    healthy_qd: np.ndarray
    healthy_deviation: np.ndarray
    max_speed: np.ndarray
    max_step: np.ndarray
    singular: np.ndarray

    @property
    def average_jump(self) -> float:
        """Mean jump norm over the lock times, rad/s."""
        return float(self.jump_norm.mean())

    @property
    def average_acceleration(self) -> float:
        """Mean acceleration demand ||jump|| / dt, rad/s^2."""
        return self.average_jump / self.dt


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


def coefficient_table(c_table: np.ndarray) -> np.ndarray:
    """Return c(t_s) tables with the hold column N set to 0, shape (B, N + 1)."""
    table = np.array(np.atleast_2d(c_table), dtype=float)
    table[:, -1] = 0.0
    return table


def free_run(model: ArmModel, path: TaskPath, q0: np.ndarray, c_table: np.ndarray) -> FreeRun:
    """
    Run the task lock-free with every row of ``c_table`` (eq. 18-19).

    :param q0: start configuration, shape (n,), rad.
    :param c_table: c(t_s), shape (N + 1,) or (B, N + 1), rad^2/(m^3 s).
    """
    table = coefficient_table(c_table)
    run = healthy_runs(model, path, q0, table)
    return FreeRun(c=table, q=run.q, qd=run.qd, deviation=run.deviation)


def lock_commands_of_run(model: ArmModel, path: TaskPath, run: FreeRun,
                         locked: tuple[int, ...]) -> np.ndarray:
    """
    Return the first reduced command after a lock at every step f = 1..N, (B, N, n), rad/s.

    The command computed at q_f with c(t_f) on the Jacobian without the ``locked`` columns
    (eq. 29): the lock command ~qd_{f+1} of eq. (14).
    """
    healthy = healthy_mask(model.n_joints, locked)
    terms = rate_terms(model, run.q[:, 1:], path.velocity[None, 1:], healthy)
    return terms.command(run.c[:, 1:])


def sweep_of_run(model: ArmModel, path: TaskPath, run: FreeRun, locked: tuple[int, ...],
                 row: int = 0) -> SweepResult:
    """
    Lock ``locked`` at every step 1..N of lock-free run ``row``.

    :param run: the lock-free run(s) of the c(t) to sweep.
    :param locked: indices of the joints that lock together.
    """
    steps = np.arange(1, path.n_steps + 1)
    q, qd, deviation, c = run.q[row], run.qd[row], run.deviation[row], run.c[row]
    healthy = healthy_mask(model.n_joints, locked)
    cont = locked_runs(model, path, q[steps], steps, healthy, np.repeat(c[None], len(steps), 0))
    jump = cont.lock_command - qd[steps]
    prefix = np.maximum.accumulate(np.abs(deviation), axis=0)[steps]
    held = np.vstack([qd, np.zeros((1, model.n_joints))])
    return SweepResult(times=path.times[steps], jump=jump,
                       jump_norm=np.linalg.norm(jump, axis=1),
                       max_deviation=np.maximum(prefix, cont.max_deviation),
                       healthy_max_step=float(np.linalg.norm(np.diff(held, axis=0),
                                                             axis=1).max()),
                       dt=path.dt, c=c.copy(), healthy_qd=held, healthy_deviation=deviation,
                       max_speed=cont.max_speed, max_step=cont.max_step,
                       singular=cont.singular)


def lock_sweep(model: ArmModel, path: TaskPath, q0: np.ndarray, c_table: np.ndarray,
               locked: tuple[int, ...]) -> SweepResult:
    """Lock ``locked`` at every step 1..N with c = c_table (shape (N + 1,), per step)."""
    return sweep_of_run(model, path, free_run(model, path, q0, function_table(c_table, path)),
                        locked)
