"""
Verification sweep (Section 4.4): a lock at every control interval with a given c_k(t).

With c depending on t only, the lock-free run is the same for every lock time, so one run and
one batched continuation of all N lock steps give every jump.
"""

from dataclasses import dataclass

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.joint_lock import healthy_mask
from fault_tolerant_planner.core.path import TaskPath
from fault_tolerant_planner.core.simulation import function_table, healthy_runs, locked_runs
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


def lock_sweep(model: ArmModel, path: TaskPath, q0: np.ndarray, c_table: np.ndarray,
               locked: tuple[int, ...]) -> SweepResult:
    """Lock ``locked`` at every step 1..N with c = c_table (shape (N + 1,), per step)."""
    table = function_table(c_table, path)
    run = healthy_runs(model, path, q0, table)
    steps = np.arange(1, path.n_steps + 1)
    cont = locked_runs(model, path, run.q[0, steps], steps,
                       healthy_mask(model.n_joints, locked), np.repeat(table, len(steps), 0))
    jump = cont.lock_command - run.qd[0, steps]
    prefix = np.maximum.accumulate(np.abs(run.deviation[0]), axis=0)[steps]
    qd = np.vstack([run.qd[0], np.zeros((1, model.n_joints))])
    return SweepResult(times=path.times[steps], jump=jump,
                       jump_norm=np.linalg.norm(jump, axis=1),
                       max_deviation=np.maximum(prefix, cont.max_deviation),
                       healthy_max_step=float(np.linalg.norm(np.diff(qd, axis=0), axis=1).max()),
                       dt=path.dt, c=table[0], healthy_qd=qd, healthy_deviation=run.deviation[0],
                       max_speed=cont.max_speed, max_step=cont.max_step,
                       singular=cont.singular)
