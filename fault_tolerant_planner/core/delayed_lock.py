"""A lock the planner learns of late: the joint freezes at t_f, the switch comes d steps later.

Until step f + d the planner still commands every joint with the full Jacobian (eq. 18, first
line); from step f on the locked joint does not move whatever it is commanded, so the
end-effector leaves the path by ^kJ's missing column; from step f + d the reduced Jacobian
takes over (eq. 18, second line). With d = 0 this is the run of :func:`trajectory.simulate`.
This is the paper's "time delay problem" made measurable: what a detection delay costs in
jump and in end-effector deviation.
"""

from dataclasses import dataclass

import numpy as np

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.joint_lock import healthy_mask
from fault_tolerant_planner.core.kinematics import forward_kinematics
from fault_tolerant_planner.core.path import TaskPath
from fault_tolerant_planner.core.resolved_rate import rate_terms


@dataclass(frozen=True)
class DelayedLockRun:
    """One run with a late switch.

    :ivar commanded: commands qd_0..qd_{N+1}, shape (N + 2, n), rad/s.
    :ivar applied: what the joints did (locked joint 0 from the lock on), same shape, rad/s.
    :ivar switch_jump: commanded step at the switch, shape (n,), rad/s.
    :ivar lock_jump: step of the applied velocity at the lock, shape (n,), rad/s.
    :ivar max_deviation: max |p_e - x_d| per axis, shape (3,), m.
    """

    commanded: np.ndarray
    applied: np.ndarray
    switch_jump: np.ndarray
    lock_jump: np.ndarray
    max_deviation: np.ndarray


def simulate_delayed_switch(model: ArmModel, path: TaskPath, q0: np.ndarray,
                            c_of_t: np.ndarray, locked: tuple[int, ...], lock_step: int,
                            delay_steps: int) -> DelayedLockRun:
    """Run the task with the lock at step ``lock_step`` and the switch ``delay_steps`` later.

    :param c_of_t: c at each step, shape (N + 1,), rad^2/(m^3 s).
    """
    n_steps, n = path.n_steps, model.n_joints
    switch = lock_step + delay_steps
    if not 0 <= lock_step <= switch <= n_steps:
        raise ValueError('need 0 <= lock_step <= lock_step + delay_steps <= N')
    all_joints, reduced = healthy_mask(n), healthy_mask(n, locked)
    q = np.array(q0, dtype=float)
    commanded, applied = np.zeros((n_steps + 2, n)), np.zeros((n_steps + 2, n))
    qs = [q.copy()]
    for s in range(n_steps):
        mask = reduced if s >= switch else all_joints
        command = rate_terms(model, q, path.velocity[s], mask).command(c_of_t[s])
        commanded[s + 1] = command
        applied[s + 1] = np.where(reduced, command, 0.0) if s >= lock_step else command
        q = q + applied[s + 1] * path.dt
        qs.append(q.copy())
    deviation = forward_kinematics(model, np.array(qs)) - path.position
    return DelayedLockRun(
        commanded=commanded, applied=applied,
        switch_jump=commanded[switch + 1] - commanded[switch],
        lock_jump=applied[lock_step + 1] - applied[lock_step],
        max_deviation=np.abs(deviation).max(axis=0))
