"""
Step-by-step model of the closed loop: a late switch and task-space feedback.

The joint freezes at step f (t_f = f dt): from the command computed at q_f on, it does not
move whatever it is commanded. The planner learns of it ``delay_steps`` later: until step
f + d it still commands every joint with the full Jacobian (eq. 18, first line), so the
end-effector leaves the path by the locked joint's missing motion (eq. 5-6); from step f + d
the reduced Jacobian takes over (eq. 18, second line). Optionally the commanded task velocity
carries feedback, xd_d + K (x_d - p_e) (see :mod:`online_planner`). With d = 0 and K = 0 this
is the run of :func:`trajectory.simulate`. This is the paper's "time delay problem" made
measurable.
"""

from dataclasses import dataclass

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.joint_lock import healthy_mask
from fault_tolerant_planner.core.path import TaskPath
from fault_tolerant_planner.core.resolved_rate import rate_terms
import numpy as np


@dataclass(frozen=True)
class LoopRun:
    """
    One run of the step-by-step model.

    :ivar times: t_s, shape (N + 1,), s.
    :ivar q: q_s, shape (N + 1, n), rad.
    :ivar qd: commands qd_0..qd_{N+1}, shape (N + 2, n), rad/s (qd_{N+1}: the hold, 0).
    :ivar applied: what the joints did (locked joint 0 from the lock on), same shape, rad/s.
    :ivar position: p_e(q_s), shape (N + 1, 3), m.
    :ivar deviation: p_e(q_s) - x_d(t_s), shape (N + 1, 3), m.
    :ivar lock_step: f or None.  :ivar switch_step: f + d or None.
    """

    times: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    applied: np.ndarray
    position: np.ndarray
    deviation: np.ndarray
    lock_step: int | None
    switch_step: int | None

    @property
    def jump(self) -> np.ndarray:
        """Commanded step at the switch, ~qd_{f+d+1} - qd_{f+d}, shape (n,), rad/s."""
        if self.switch_step is None:
            raise ValueError('lock-free run has no jump')
        return self.qd[self.switch_step + 1] - self.qd[self.switch_step]

    @property
    def lock_jump(self) -> np.ndarray:
        """Step of the applied velocity at the lock, shape (n,), rad/s."""
        return self.applied[self.lock_step + 1] - self.applied[self.lock_step]

    @property
    def max_deviation(self) -> np.ndarray:
        """Max |p_e - x_d| per axis, shape (3,), m."""
        return np.abs(self.deviation).max(axis=0)


def simulate_loop(model: ArmModel, path: TaskPath, q0: np.ndarray, c_table: np.ndarray, *,
                  locked: tuple[int, ...] = (), lock_step: int | None = None,
                  delay_steps: int = 0, gain: float = 0.0) -> LoopRun:
    """
    Run the task one step at a time (eq. 18-19) with a late switch and feedback.

    :param c_table: c at each step, shape (N + 1,), rad^2/(m^3 s).
    :param locked: joints that lock at ``lock_step``.
    :param delay_steps: d, control intervals between the lock and the planner's switch.
    :param gain: K of the task-space feedback, 1/s (0: open loop, as the paper).
    """
    n_steps, n = path.n_steps, model.n_joints
    switch = None if lock_step is None else lock_step + delay_steps
    if lock_step is not None and not 0 <= lock_step <= switch <= n_steps:
        raise ValueError('need 0 <= lock_step <= lock_step + delay_steps <= N')
    all_joints, reduced = healthy_mask(n), healthy_mask(n, locked)
    q = np.array(q0, dtype=float)
    qd, applied = np.zeros((n_steps + 2, n)), np.zeros((n_steps + 2, n))
    qs, position = np.empty((n_steps + 1, n)), np.empty((n_steps + 1, 3))
    for s in range(n_steps + 1):
        switched = switch is not None and s >= switch
        mask = reduced if switched else all_joints
        frozen = lock_step is not None and s >= lock_step
        probe = rate_terms(model, q, np.zeros(3), mask)
        qs[s], position[s] = q, probe.position
        if s == n_steps:
            if lock_step == n_steps:
                applied[s + 1] = 0.0
            break                                        # the hold after the task is zero
        xd = path.velocity[s] + gain * (path.position[s] - probe.position)
        qd[s + 1] = rate_terms(model, q, xd, mask).command(c_table[s])
        applied[s + 1] = np.where(reduced, qd[s + 1], 0.0) if frozen else qd[s + 1]
        q = q + applied[s + 1] * path.dt
    return LoopRun(times=path.times, q=qs, qd=qd, applied=applied, position=position,
                   deviation=position - path.position, lock_step=lock_step,
                   switch_step=switch)
