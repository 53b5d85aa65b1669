"""
Constant-c runs shared across lock steps, lock commands, and the feasibility of (c, t_f).

A pair (c, f) is feasible (Section 3.2 step d, eq. 12 and 26) when, over the whole task with a
lock at step f,

* every axis of the end-effector deviation stays within the threshold l (eq. 26),
* every commanded joint speed stays within the velocity limit (eq. 12, g_1 <= 0),
* every step change of a joint velocity, divided by dt, stays within the acceleration limit
  (eq. 12, g_2 <= 0), except the step at the lock itself, which is the objective (eq. 14),
* the (reduced) Jacobian stays regular.

Before the lock a constant-c run does not depend on f, so :class:`PreLock` holds B such runs
with running maxima, and any (c, f) is continued from it with :func:`check_after_lock`.
"""

from dataclasses import dataclass

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.path import TaskPath
from fault_tolerant_planner.core.resolved_rate import rate_terms
from fault_tolerant_planner.core.simulation import (
    constant_table, healthy_runs, HealthyRuns, locked_runs)
import numpy as np


@dataclass(frozen=True)
class PreLock:
    """
    G lock-free constant-c runs with running maxima up to each step.

    :ivar c: the constants, shape (G,), rad^2/(m^3 s).
    :ivar table: per-step coefficients, shape (G, N + 1).
    :ivar runs: the runs.
    :ivar deviation_prefix: max_{s' <= s} |p_e - x_d| per axis, shape (G, N + 1, 3), m.
    :ivar speed_prefix: max_{s' <= s} |qd_s'|, shape (G, N + 1, n), rad/s.
    :ivar step_prefix: max_{s' <= s} |qd_s' - qd_{s'-1}|, shape (G, N + 1, n), rad/s.
    :ivar singular_prefix: a singular Jacobian met up to step s, shape (G, N + 1).
    """

    c: np.ndarray
    table: np.ndarray
    runs: HealthyRuns
    deviation_prefix: np.ndarray
    speed_prefix: np.ndarray
    step_prefix: np.ndarray
    singular_prefix: np.ndarray


def prelock_runs(model: ArmModel, path: TaskPath, q0: np.ndarray, c_values: np.ndarray,
                 *, last_step: int | None = None) -> PreLock:
    """Run G constant-c lock-free runs (one batch) and their running maxima."""
    c_values = np.atleast_1d(np.asarray(c_values, dtype=float))
    table = constant_table(c_values, path)
    runs = healthy_runs(model, path, q0, table, last_step=last_step)
    steps = np.abs(np.diff(runs.qd, axis=1, prepend=0.0))
    bad = ~np.isfinite(runs.qd).all(axis=-1)
    return PreLock(c=c_values, table=table, runs=runs,
                   deviation_prefix=np.maximum.accumulate(np.abs(runs.deviation), axis=1),
                   speed_prefix=np.maximum.accumulate(np.abs(runs.qd), axis=1),
                   step_prefix=np.maximum.accumulate(steps, axis=1),
                   singular_prefix=np.logical_or.accumulate(bad, axis=1))


@dataclass(frozen=True)
class LockCandidates:
    """
    Lock commands and pre-lock feasibility of every (c, f) pair.

    :ivar lock_steps: f, shape (F,).
    :ivar jump: ~qd_{f+1} - qd_f, shape (G, F, n), rad/s (eq. 14).
    :ivar jump_norm: shape (G, F), rad/s.
    :ivar prelock_ok: the run up to and including the lock command meets every constraint,
        shape (G, F).
    """

    lock_steps: np.ndarray
    jump: np.ndarray
    jump_norm: np.ndarray
    prelock_ok: np.ndarray


def lock_candidates(model: ArmModel, path: TaskPath, prelock: PreLock, healthy: np.ndarray,
                    lock_steps: np.ndarray, threshold: np.ndarray) -> LockCandidates:
    """Evaluate the first reduced command of every (c, f) in one batch."""
    lock_steps = np.asarray(lock_steps, dtype=int)
    q = prelock.runs.q[:, lock_steps]                                       # (G, F, n)
    terms = rate_terms(model, q, path.velocity[lock_steps][None], healthy)
    command = terms.command(prelock.table[:, lock_steps])
    jump = command - prelock.runs.qd[:, lock_steps]
    ok = ((prelock.deviation_prefix[:, lock_steps] <= threshold).all(axis=-1)
          & (prelock.speed_prefix[:, lock_steps] <= model.velocity_limit).all(axis=-1)
          & (prelock.step_prefix[:, lock_steps] <= model.acceleration_limit * path.dt
             ).all(axis=-1)
          & (np.abs(command) <= model.velocity_limit).all(axis=-1)
          & ~prelock.singular_prefix[:, lock_steps] & np.isfinite(terms.w))
    return LockCandidates(lock_steps=lock_steps, jump=jump,
                          jump_norm=np.linalg.norm(jump, axis=-1), prelock_ok=ok)


@dataclass(frozen=True)
class AfterLock:
    """
    The part of K (c, f) runs after the lock.

    :ivar feasible: every constraint met over the whole task, shape (K,).
    :ivar max_deviation: max |p_e - x_d| per axis over the whole task, shape (K, 3), m.
    """

    feasible: np.ndarray
    max_deviation: np.ndarray


def check_after_lock(model: ArmModel, path: TaskPath, prelock: PreLock,
                     candidates: LockCandidates, healthy: np.ndarray, threshold: np.ndarray,
                     c_index: np.ndarray, step_index: np.ndarray) -> AfterLock:
    """Continue K pairs (c_index[k], lock_steps[step_index[k]]) to the end, in one batch."""
    c_index, step_index = np.asarray(c_index, dtype=int), np.asarray(step_index, dtype=int)
    f = candidates.lock_steps[step_index]
    cont = locked_runs(model, path, prelock.runs.q[c_index, f], f, healthy,
                       prelock.table[c_index])
    deviation = np.maximum(prelock.deviation_prefix[c_index, f], cont.max_deviation)
    feasible = (candidates.prelock_ok[c_index, step_index]
                & (cont.max_deviation <= threshold).all(axis=-1)
                & (cont.max_speed <= model.velocity_limit).all(axis=-1)
                & (cont.max_step <= model.acceleration_limit * path.dt).all(axis=-1)
                & ~cont.singular)
    return AfterLock(feasible=feasible, max_deviation=deviation)
