"""
The jump a recorded lock would have had with c = 0: the same task in the core's simulation.

For a lock during a goal's task, the goal is planned again as the planner did (same start
configuration, taken from the recorded ``joint_states`` at the task's first command, with the
arm at rest; same locked joints and parameters), then
:func:`~fault_tolerant_planner.core.delayed_lock.simulate_loop` runs the task on the planned
(reduced) arm with the recorded lock tick and switch tick (from ``planner/task_time``), once
with the plan's c(t) and once with c = 0.
"""

from fault_tolerant_planner import topics
from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.delayed_lock import simulate_loop
from fault_tolerant_planner.core.goal_planning import ALL_HEALTHY, plan_goal
from fault_tolerant_planner.tools.log_reader import stamp_ns, time_ns
import numpy as np


def names_of(text: str) -> list[str]:
    """Return the joint names of a status list value such as ``'[joint_2, joint_6]'``."""
    inner = text.strip().strip('[]').strip()
    return [n.strip() for n in inner.split(',')] if inner else []


def simulated_jumps(messages: list, model: ArmModel, *, points: np.ndarray, moving_ns: int,
                    locked: list[str], joint: str, lock_ns: int, jump_stamp_ns: int,
                    planner: dict, default_candidate: str, threshold: np.ndarray,
                    dt: float, gain: float) -> dict:
    """
    Return the simulated jumps of a lock during a goal's task, rad/s.

    :param messages: the recording's ``joint_states`` and ``planner/task_time`` messages.
    :param points: the goal's points, shape (M, 3), m.
    :param moving_ns: log time of the goal's first ``moving`` status, ns.
    :param locked: joints locked when the goal was planned.  :param joint: the one that locks.
    :param lock_ns: log time of the recorded ``fault/joint_lock``, ns.
    :param jump_stamp_ns: stamp of the ``planner/velocity_jump`` message, ns.
    :param planner: the task file's planner parameters.
    :return: {``'lock_tick'``, ``'switch_tick'``, ``'simulated_jump_norm_rad_s'`` (with the
        plan's c(t)), ``'c0_jump_norm_rad_s'``, ``'method'`` (of the plan made again)}, or
        {``'simulation'``: why not}.
    """
    ticks = [m for m in messages if m.topic == '/' + topics.TASK_TIME.name]
    states = [m for m in messages if m.topic == '/' + topics.JOINT_STATES.name]
    first = next((m for m in ticks if m.log_time_ns >= moving_ns
                  and time_ns(m.message.time_ref) == 0), None)
    before = [m for m in states if first is not None and m.log_time_ns <= first.log_time_ns]
    at_lock = [m for m in ticks if m.log_time_ns <= lock_ns]
    switch = next((m for m in ticks if stamp_ns(m.message) == jump_stamp_ns), None)
    if first is None or not before or not at_lock or switch is None:
        return {'simulation': 'the task start, the lock tick or the switch tick is not '
                              'in the recording'}
    state = before[-1].message
    q0 = np.array([state.position[list(state.name).index(n)] for n in model.joint_names])
    lock_tick = int(round(time_ns(at_lock[-1].message.time_ref) * 1e-9 / dt))
    switch_tick = int(round(time_ns(switch.message.time_ref) * 1e-9 / dt))
    candidates = planner.get('lock_candidates', default_candidate)
    candidates = [candidates] if isinstance(candidates, str) else list(candidates)
    indices = (ALL_HEALTHY if candidates == ['any']
               else [model.joint_index(n) for n in candidates])
    plan = plan_goal(model, q0, points, locked=[model.joint_index(n) for n in locked],
                     lock_candidates=indices, dt=dt, threshold=threshold,
                     max_tip_speed=float(planner.get('max_tip_speed', 0.3)),
                     max_tip_accel=float(planner.get('max_tip_accel', 0.15)))
    if not plan.success or not 0 <= lock_tick <= switch_tick <= plan.path.n_steps:
        return {'simulation': f'the goal planned again: {plan.reason or "ticks off the path"}'}
    reduced = plan.arm
    k = reduced.index(model.joint_index(joint))
    q0r = reduced.reduce(q0)
    out = {'lock_tick': lock_tick, 'switch_tick': switch_tick, 'method': str(plan.method)}
    for key, table in (('simulated_jump_norm_rad_s', plan.c_of_t(plan.path.times)),
                       ('c0_jump_norm_rad_s', np.zeros(plan.path.n_steps + 1))):
        run = simulate_loop(reduced.arm, plan.path, q0r, np.asarray(table, dtype=float),
                            locked=(k,), lock_step=lock_tick,
                            delay_steps=switch_tick - lock_tick, gain=gain)
        out[key] = float(np.linalg.norm(run.jump))
    return out
