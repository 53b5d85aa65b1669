"""One complete run of the task, recorded step by step, with its metrics (eq. 11-14, 27-28)."""

from dataclasses import dataclass

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.joint_lock import healthy_mask
from fault_tolerant_planner.core.kinematics import forward_kinematics
from fault_tolerant_planner.core.path import TaskPath
from fault_tolerant_planner.core.simulation import (
    constant_table, function_table, healthy_runs, locked_runs)
import numpy as np


@dataclass(frozen=True)
class Trajectory:
    """
    A recorded run; step s is at t_s = s dt, s = 0..N.

    :ivar times: t_s, shape (N + 1,), s.
    :ivar q: q_s, shape (N + 1, n), rad.
    :ivar qd: joint velocities qd_0..qd_{N+1}, shape (N + 2, n), rad/s; qd_s is the velocity
        of the interval (t_{s-1}, t_s] (the paper's qd(t_s)), qd_0 = 0 and qd_{N+1} is the
        hold after the task (zero, or the lock command if the lock is at step N).
    :ivar position: p_e(q_s), shape (N + 1, 3), m.
    :ivar desired: x_d(t_s), shape (N + 1, 3), m.
    :ivar c: coefficient used at each step, shape (N + 1,), rad^2/(m^3 s).
    :ivar lock_step: f, or None for a lock-free run.
    :ivar locked: indices of the locked joints after f.
    :ivar dt: control interval, s.
    """

    times: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    position: np.ndarray
    desired: np.ndarray
    c: np.ndarray
    lock_step: int | None
    locked: tuple[int, ...]
    dt: float

    @property
    def deviation(self) -> np.ndarray:
        """p_e - x_d, shape (N + 1, 3), m (eq. 11)."""
        return self.position - self.desired

    @property
    def max_deviation(self) -> np.ndarray:
        """max_s |p_e - x_d| per axis, shape (3,), m (eq. 26)."""
        return np.abs(self.deviation).max(axis=0)

    @property
    def jump(self) -> np.ndarray:
        """Velocity jump at the lock ~qd_{f+1} - qd_f, shape (n,), rad/s (eq. 14, 28)."""
        if self.lock_step is None:
            raise ValueError('lock-free run has no lock jump')
        return self.qd[self.lock_step + 1] - self.qd[self.lock_step]

    @property
    def step_changes(self) -> np.ndarray:
        """qd_{s+1} - qd_s for s = 0..N, shape (N + 1, n), rad/s (eq. 28)."""
        return np.diff(self.qd, axis=0)

    @property
    def max_step_change(self) -> float:
        """max_s ||qd_{s+1} - qd_s|| over the task, rad/s (eq. 27)."""
        return float(np.linalg.norm(self.step_changes, axis=1).max())


def simulate(model: ArmModel, path: TaskPath, q0: np.ndarray, c: float | np.ndarray = 0.0,
             *, locked: tuple[int, ...] = (), lock_step: int | None = None) -> Trajectory:
    """
    Run the compensated resolved-rate law over the whole task (eq. 18-19, 29).

    :param q0: start configuration, shape (n,), rad.
    :param c: a constant, or a per-step table of shape (N + 1,), rad^2/(m^3 s).
    :param locked: indices of the joints that lock at ``lock_step``.
    :param lock_step: f with t_f = f dt, 0 <= f <= N; None for a lock-free run.
    """
    n_steps = path.n_steps
    if (lock_step is None) != (not locked):
        raise ValueError('give both locked joints and lock_step, or neither')
    if lock_step is not None and not 0 <= lock_step <= n_steps:
        raise ValueError(f'lock_step {lock_step} outside 0..{n_steps}')
    c = np.asarray(c, dtype=float)
    table = constant_table(c, path) if c.ndim == 0 else function_table(c, path)
    healthy = healthy_runs(model, path, q0, table)
    q, qd = healthy.q[0], np.vstack([healthy.qd[0], np.zeros((1, model.n_joints))])
    if lock_step is not None:
        cont = locked_runs(model, path, q[lock_step][None], np.array([lock_step]),
                           healthy_mask(model.n_joints, locked), table, record=True)
        q = np.vstack([q[:lock_step + 1], cont.q[0, lock_step + 1:]])
        qd = np.vstack([qd[:lock_step + 1], cont.qd[0, lock_step + 1:]])
    return Trajectory(times=path.times, q=q, qd=qd, position=forward_kinematics(model, q),
                      desired=path.position, c=table[0], lock_step=lock_step,
                      locked=tuple(sorted(locked)), dt=path.dt)


@dataclass(frozen=True)
class LimitReport:
    """
    Joint limits of eq. (12) and the joint position limits against a run.

    :ivar max_speed: max_s |qd_j|, shape (n,), rad/s.
    :ivar max_acceleration: max_s |qd_{s+1} - qd_s| / dt, shape (n,), rad/s^2, over the
        planned motion (the step at the lock is excluded: it is the objective, reported apart).
    :ivar speed_exceeded: per joint, shape (n,).  :ivar acceleration_exceeded: likewise.
    :ivar min_position: min_s q_j, shape (n,), rad.  :ivar max_position: max_s q_j, rad.
    :ivar position_exceeded: per joint, q_j left [lower_j, upper_j] at some step, shape (n,).
    """

    max_speed: np.ndarray
    max_acceleration: np.ndarray
    speed_exceeded: np.ndarray
    acceleration_exceeded: np.ndarray
    min_position: np.ndarray
    max_position: np.ndarray
    position_exceeded: np.ndarray

    @property
    def ok(self) -> bool:
        """No limit exceeded."""
        return not (self.speed_exceeded.any() or self.acceleration_exceeded.any()
                    or self.position_exceeded.any())


def check_limits(model: ArmModel, trajectory: Trajectory) -> LimitReport:
    """Compare a run with the model's velocity and acceleration limits (eq. 12) and its range."""
    steps = np.abs(trajectory.step_changes) / trajectory.dt
    if trajectory.lock_step is not None:
        steps = np.delete(steps, trajectory.lock_step, axis=0)
    speed = np.abs(trajectory.qd).max(axis=0)
    accel = steps.max(axis=0)
    low, high = trajectory.q.min(axis=0), trajectory.q.max(axis=0)
    return LimitReport(max_speed=speed, max_acceleration=accel,
                       speed_exceeded=speed > model.velocity_limit,
                       acceleration_exceeded=accel > model.acceleration_limit,
                       min_position=low, max_position=high,
                       position_exceeded=(low < model.position_lower)
                       | (high > model.position_upper))
