"""
Plan a task at run time from a goal: the path, its c(t) for an unexpected lock, verified.

From the measured configuration q, a target tip position or waypoints (straight segments,
:mod:`waypoint_path`) and the joints already locked (frozen at their angles: the task is
planned on the :func:`reduced_arm.reduced_arm`), :func:`plan_goal`

1. rejects what no c(t) can fix, with a one-line reason: fewer than 3 healthy joints, a point
   beyond the arm's reach, a lock-free run with c = 0 that meets a singular Jacobian (or
   passes below the safety layer's sigma_0, where the planner would damp and drop the
   null-space term) or breaks a limit of eq. (12) or the threshold of eq. (26);
2. fits c(t) for a lock of the candidate joints (:func:`fast_fit.fit_fast`, the direct
   method's objective, eq. 30, with eq. 32 built in);
3. verifies it as precompute does: :func:`verification.check_coefficient` on the exact sweeps
   of every lock step of every candidate (eq. 12 speed and acceleration of the lock-free and
   of each locked run at every step, eq. 26, finite commands, the step at c(t)'s ends against
   the largest lock jump with c = 0, precompute's segment-point rule), the lock-free run above
   sigma_0, and the gain over c = 0 of precompute (:data:`MIN_GAIN` on the weighted mean
   jump, and for several joints no joint's mean jump may grow). A c(t) that fails is
   replaced by c = 0, the reason kept (no shrink of c(t) is tried: each try is a sweep).

With several candidates, those whose lock already fails the checks with c = 0 are left out
(as precompute does for ``--joint any``), each with its reason. The c(t) has the task's time
axis: ``c_of_t(t)`` for t in [0, T], zero outside.
"""

from collections.abc import Iterable
from dataclasses import dataclass, field
import time

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.direct_fit import BernsteinCoefficient
from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.core.fast_fit import FastFit, fit_fast
from fault_tolerant_planner.core.kinematics import forward_kinematics, position_jacobian
from fault_tolerant_planner.core.methods import Method
from fault_tolerant_planner.core.path import TaskPath
from fault_tolerant_planner.core.reduced_arm import reduced_arm, ReducedArm
from fault_tolerant_planner.core.safe_command import SafetySettings, TASK_DIMENSION
from fault_tolerant_planner.core.sweep import free_run, FreeRun, sweep_of_run
from fault_tolerant_planner.core.verification import (
    check_coefficient, check_run, CoefficientCheck)
from fault_tolerant_planner.core.waypoint_path import goal_path
import numpy as np

ALL_HEALTHY = 'all'
MIN_GAIN = 1e-3      # as precompute: c(t) must beat c = 0 on its objective by 0.1 %
DEFAULT_THRESHOLD = (0.01, 0.01, 0.01)


@dataclass(frozen=True)
class GoalPlan:
    """
    The outcome of :func:`plan_goal`.

    :ivar success: the goal is accepted (the path may be followed with ``c_of_t``).
    :ivar reason: one line: why it is rejected, or why c = 0 is used; ``''`` otherwise.
    :ivar path: the task path (None if rejected before it was made).
    :ivar c_of_t: c(t), rad^2/(m^3 s), t in s of the task (zero for c = 0).
    :ivar method: ``Method.DIRECT`` (a verified c(t)) or ``Method.NONE`` (c = 0).
    :ivar expected_reduction: 1 - (weighted mean jump with c(t)) / (with c = 0) over every
        lock step of the candidates, from the verification sweeps (0 with c = 0).
    :ivar arm: the arm planned on (locked joints folded away) and how it maps to the full one.
    :ivar locked: joints already locked (full-arm indices).
    :ivar candidates: joints whose unexpected lock c(t) covers (full-arm indices).
    :ivar left_out: candidates not covered, {joint name: reason}.
    :ivar mean_jump: per candidate, mean jump over the lock steps with the c(t) in use, rad/s.
    :ivar mean_jump_zero: the same with c = 0, rad/s.
    :ivar check: the checks of the c(t) in use (c = 0: of its locked runs), or None.
    :ivar fit_check: the checks of the fitted c(t), used or not, or None.
    :ivar fit: the fit (None if none was made).
    :ivar timings: seconds per stage, and ``'total'``.
    """

    success: bool
    reason: str
    path: TaskPath | None
    c_of_t: BernsteinCoefficient
    method: Method
    expected_reduction: float
    arm: ReducedArm | None
    locked: tuple[int, ...]
    candidates: tuple[int, ...] = ()
    left_out: dict = field(default_factory=dict)
    mean_jump: dict = field(default_factory=dict)
    mean_jump_zero: dict = field(default_factory=dict)
    check: CoefficientCheck | None = None
    fit_check: CoefficientCheck | None = None
    fit: FastFit | None = None
    timings: dict = field(default_factory=dict)

    @property
    def planning_time(self) -> float:
        """Return the time from the call to the verified plan, s."""
        return float(self.timings.get('total', float('nan')))

    @property
    def start(self) -> np.ndarray | None:
        """Return the reduced arm's start configuration, shape (m,), rad."""
        return None if self.arm is None else self.arm.reduce(self.arm.angles)


def plan_goal(model: ArmModel, q: np.ndarray, goal: np.ndarray, *,
              locked: Iterable[int] = (), lock_candidates: int | Iterable[int] | str = (),
              dt: float = 0.05, threshold: np.ndarray = DEFAULT_THRESHOLD,
              max_tip_speed: float | None = None, max_tip_accel: float | None = None,
              duration: float | None = None, blend: float | None = None, degree: int = 6,
              safety: SafetySettings = SafetySettings()) -> GoalPlan:
    """
    Plan the task to ``goal`` from ``q`` and its c(t) for a lock of ``lock_candidates``.

    :param model: the full arm.
    :param q: measured joint angles, shape (n,), rad (locked joints at their lock angles).
    :param goal: target tip position, shape (3,), or waypoints in order, shape (M, 3), m, in
        the arm's base frame; orientation is not part of the task.
    :param locked: indices of the joints already locked.
    :param lock_candidates: index, indices, or :data:`ALL_HEALTHY`, of the joints whose
        unexpected lock c(t) is for; locked ones are skipped.
    :param dt: control interval, s.  :param threshold: l of eq. (26), shape (3,), m.
    :param max_tip_speed: tip speed v, m/s, and :param max_tip_accel: a, m/s^2, that time
        the segments (:func:`waypoint_path.goal_path`).
    :param duration: total task time T, s (instead of, or scaling, the tip limits).
    :param blend: t_a of a single segment with ``duration``, s.
    :param degree: Bernstein degree of c(t).
    :param safety: the planner's safety layer (sigma_0).
    :raises ConfigError: malformed arguments (q, indices, threshold): not a goal's fault.
    """
    started = time.perf_counter()
    timings: dict = {}
    clock = [started]

    def mark(stage: str) -> None:
        now = time.perf_counter()
        timings[stage], clock[0] = now - clock[0], now

    n = model.n_joints
    q = np.asarray(q, dtype=float)
    if q.shape != (n,) or not np.all(np.isfinite(q)):
        raise ConfigError('configuration', f'must be {n} finite joint angles (rad), got '
                          f'shape {q.shape}')
    threshold = np.asarray(threshold, dtype=float)
    if threshold.shape != (3,) or not np.all(threshold > 0):
        raise ConfigError('position_threshold', 'must be 3 numbers > 0 (m)')
    locked = tuple(sorted({_index(k, n, 'locked') for k in locked}))
    candidates = _candidates(lock_candidates, n)
    zero_c = BernsteinCoefficient(weights=np.zeros(degree + 1), duration=1.0)

    def reject(reason: str, path: TaskPath | None = None, arm: ReducedArm | None = None
               ) -> GoalPlan:
        timings['total'] = time.perf_counter() - started
        return GoalPlan(False, reason, path, zero_c, Method.NONE, 0.0, arm, locked,
                        timings=timings)

    healthy = n - len(locked)
    if healthy < TASK_DIMENSION:
        names = ', '.join(model.joint_names[i] for i in range(n) if i not in locked) or 'none'
        return reject(f'{healthy} healthy joints left ({names}): a 3-D position needs at '
                      f'least {TASK_DIMENSION}')
    reduced = reduced_arm(model, q, locked)
    arm, q0 = reduced.arm, reduced.reduce(q)
    points = np.atleast_2d(np.asarray(goal, dtype=float))
    far = _out_of_reach(arm, points)
    if far:
        return reject(far, arm=reduced)
    try:
        path = goal_path(forward_kinematics(arm, q0), points, dt=dt,
                         max_tip_speed=max_tip_speed, max_tip_accel=max_tip_accel,
                         duration=duration, blend=blend)
    except ConfigError as exc:
        return reject(str(exc), arm=reduced)
    zero_c = BernsteinCoefficient(weights=np.zeros(degree + 1), duration=path.duration)
    mark('path')
    zero_run = free_run(arm, path, q0, np.zeros(path.n_steps + 1))
    problem = _task_problem(arm, path, zero_run, threshold, safety, q0)
    mark('c0_run')
    if problem:
        return reject(problem, path, reduced)
    names = arm.joint_names
    wanted = [k for k in candidates if k not in locked]
    notes = [] if lock_candidates == ALL_HEALTHY else [
        f'{model.joint_names[k]} is locked already' for k in candidates if k in locked]
    if arm.n_joints - 1 < TASK_DIMENSION:
        notes.append(f'a further lock would leave {arm.n_joints - 1} healthy joints: the '
                     'planner stops then, and with no redundancy now c(t) changes nothing')
        wanted = []
    joints = [reduced.index(k) for k in wanted]
    left_out, zero_sweeps = {}, {}
    for k in joints:
        zero_sweeps[k] = sweep_of_run(arm, path, zero_run, (k,))
    if len(joints) > 1:
        for k in list(joints):
            zero_check = check_coefficient(arm, path, q0, {k: zero_sweeps[k]}, threshold)
            if not zero_check.ok:
                left_out[names[k]] = zero_check.reason
                joints.remove(k)
        if not joints:
            notes.append('no candidate whose lock passes the checks with c = 0')
    mark('c0_sweeps')

    def accept(c_of_t, method, reason, fit, check, used, fit_check=None):
        zero_mean = {names[k]: zero_sweeps[k].average_jump for k in joints}
        mean = {names[k]: used[k].average_jump for k in joints}
        reduction = 0.0
        if method == Method.DIRECT:
            weights = dict(zip(joints, fit.joint_weights))
            reduction = 1.0 - (sum(weights[k] * used[k].average_jump for k in joints)
                               / sum(weights[k] * zero_sweeps[k].average_jump
                                     for k in joints))
        timings['total'] = time.perf_counter() - started
        return GoalPlan(True, reason, path, c_of_t, method, float(reduction), reduced,
                        locked, tuple(reduced.healthy[k] for k in joints), left_out, mean,
                        zero_mean, check, fit_check, fit, timings)

    if not joints:
        return accept(zero_c, Method.NONE, '; '.join(notes) or 'no lock candidate', None,
                      None, {})
    fit = fit_fast(arm, path, q0, joints, degree=degree)
    mark('fit')
    sweeps = {k: sweep_of_run(arm, path, fit.run, (k,)) for k in joints}
    kept = {k: zero_sweeps[k] for k in joints}       # the c = 0 sweeps of the joints fitted
    check = check_coefficient(arm, path, q0, sweeps, threshold, uncompensated=kept)
    why = check.reason or _sigma_problem(arm, path, fit.run, safety, 'c(t)') or _gain_failure(
        [names[k] for k in joints], fit.joint_weights, [zero_sweeps[k] for k in joints],
        [sweeps[k] for k in joints])
    mark('verification')
    if not why:
        return accept(fit.function, Method.DIRECT, '; '.join(notes + ([] if fit.converged else [
            fit.reason])), fit, check, sweeps, check)
    zero_check = check_coefficient(arm, path, q0, kept, threshold)
    reason = f'c(t) not used, c = 0 instead: {why}'
    if not zero_check.ok:
        reason += f'; with c = 0 a lock breaks a limit as well: {zero_check.reason}'
    return accept(zero_c, Method.NONE, '; '.join(notes + [reason]), fit, zero_check, zero_sweeps,
                  check)


def _index(value: object, n: int, what: str) -> int:
    """Return a joint index in 0..n-1, or raise ConfigError naming ``what``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 0 <= value < n:
        raise ConfigError(what, f'joint index must be in 0..{n - 1}, got {value!r}')
    return int(value)


def _candidates(value: int | Iterable[int] | str, n: int) -> list[int]:
    """Resolve ``lock_candidates`` to sorted indices (:data:`ALL_HEALTHY`: every joint)."""
    if isinstance(value, str):
        if value != ALL_HEALTHY:
            raise ConfigError('lock_candidates', f'must be joint indices or {ALL_HEALTHY!r}, '
                              f'got {value!r}')
        return list(range(n))
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return [_index(value, n, 'lock_candidates')]
    return sorted({_index(k, n, 'lock_candidates') for k in value})


def _out_of_reach(arm: ArmModel, points: np.ndarray) -> str:
    """Return why a point is beyond the arm's reach (:attr:`ArmModel.reach`), or ``''``."""
    if points.ndim != 2 or points.shape[1] != 3 or not np.all(np.isfinite(points)):
        return f'goal must be finite points of 3 coordinates (m), got shape {points.shape}'
    for i, point in enumerate(points):
        distance = float(np.linalg.norm(point))
        if distance > arm.reach:
            what = 'target' if len(points) == 1 else f'waypoint {i + 1}'
            return (f'{what} ({point[0]:.4g}, {point[1]:.4g}, {point[2]:.4g}) m is '
                    f"{distance:.4g} m from the base, beyond the arm's reach of "
                    f'{arm.reach:.4g} m')
    return ''


def _task_problem(arm: ArmModel, path: TaskPath, run: FreeRun, threshold: np.ndarray,
                  safety: SafetySettings, q0: np.ndarray) -> str:
    """Return why the lock-free run with c = 0 is unusable (singular, a limit), or ``''``."""
    held = np.vstack([run.qd[0], np.zeros((1, arm.n_joints))])
    check = check_run(arm, path, held, run.deviation[0], threshold, q0=q0)
    singular = [v for v in check.violations if v.check == 'singular']
    if singular:
        return f'singular on the way: {singular[0].message}'
    low = _sigma_problem(arm, path, run, safety, 'c = 0')
    if low:
        return low
    if not check.ok:
        return f'with c = 0 the task already breaks a limit: {check.summary}'
    return ''


def _sigma_problem(arm: ArmModel, path: TaskPath, run: FreeRun, safety: SafetySettings,
                   label: str) -> str:
    """Return where the lock-free run passes below sigma_0 (the planner would damp), or ''."""
    sigma = np.linalg.svd(position_jacobian(arm, run.q[0]), compute_uv=False)[:, -1]
    s = int(np.argmin(sigma))
    if sigma[s] >= safety.singular_value_threshold:
        return ''
    return (f'singular on the way: sigma_min {sigma[s]:.3g} m/rad < '
            f'{safety.singular_value_threshold:g} m/rad at t = {s * path.dt:.2f} s '
            f'(lock-free run, {label}; the planner would damp there)')


def _gain_failure(names: list[str], weights: np.ndarray, before: list, after: list) -> str:
    """
    Return why c(t) does not beat c = 0 on the weighted mean jump by MIN_GAIN, or ``''``.

    :param before: SweepResult per joint with c = 0; :param after: with c(t).
    """
    zero = sum(w * s.average_jump for w, s in zip(weights, before)) / weights.sum()
    made = sum(w * s.average_jump for w, s in zip(weights, after)) / weights.sum()
    label = 'weighted mean' if len(names) > 1 else 'mean'
    if not made < (1.0 - MIN_GAIN) * zero:
        return (f'no gain: {label} jump {made:.4g} with c(t) against {zero:.4g} with c = 0 '
                f'({1 - made / zero:+.1%})')
    for name, zero_sweep, sweep in zip(names, before, after):
        if len(names) > 1 and sweep.average_jump > zero_sweep.average_jump:
            return (f'no gain for {name}: mean jump {sweep.average_jump:.4g} rad/s with c(t) '
                    f'> {zero_sweep.average_jump:.4g} rad/s with c = 0 '
                    f'({1 - sweep.average_jump / zero_sweep.average_jump:+.1%})')
    return ''
