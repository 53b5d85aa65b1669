"""
The checks a c(t) must pass before precompute writes it, and those of any single run.

A c(t) is checked at every step s = 0..N and for a lock of each joint it is made for at every
step 1..N (:func:`check_coefficient`); one run, lock-free or locked, with :func:`check_run`.
Checked against eq. (12) (joint speed |qd| <= the velocity limit, command step / dt <= the
acceleration limit, except the step at the lock itself, which is the objective of eq. 14, as
in Section 3.2), eq. (26) (every axis of the end-effector deviation within l), every joint
angle within the arm's position limits [lower, upper] (where it has any: the DH arm has none),
a finite command, and the step at every segment point of a cut c(t) (eq. 35-37) against the largest
lock jump with c = 0. Each failed check is reported at its worst as a :class:`Violation`
whose ``message`` says in one line what failed, where and by how much.
"""

from dataclasses import dataclass

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.joint_lock import healthy_mask
from fault_tolerant_planner.core.path import TaskPath
from fault_tolerant_planner.core.simulation import function_table, locked_runs
from fault_tolerant_planner.core.trajectory import simulate
import numpy as np

FULL_TURN = 2.0 * np.pi   # rad, the scale of a joint-limit excess on a one-sided range


@dataclass(frozen=True)
class Violation:
    """
    The worst breach of one check of a c(t), where it happens and by how much.

    :ivar check: ``'speed'`` (eq. 12, g_1), ``'acceleration'`` (eq. 12, g_2), ``'position'``
        (eq. 26), ``'joint_limit'`` (a joint angle outside [lower, upper]), ``'singular'``
        (no finite command) or ``'segment_step'`` (the step of a lock-free run where c(t)
        is cut, against the largest lock jump with c = 0).
    :ivar run: ``'lock-free run'`` or ``'<joint> locked at t_f = ... s'``.
    :ivar subject: the joint (speed, acceleration, joint limit) or axis (position)
        concerned, or ``''``.
    :ivar time: t of the command (or of the configuration, for a deviation or an angle), s.
    :ivar value: the breaching value; :ivar limit: the bound it breaks (``unit``).
    :ivar uncompensated: the same quantity with c = 0, if known.
    :ivar span: for a joint limit, the joint's range upper - lower (rad; inf if one-sided).
    """

    check: str
    run: str
    subject: str
    time: float
    value: float
    limit: float
    unit: str
    uncompensated: float | None = None
    span: float | None = None

    @property
    def ratio(self) -> float:
        """
        Return value / limit (inf for a singular run).

        A joint limit, whose bound may be 0 or negative, gives 1 + excess / span instead (the
        excess over a full turn for a one-sided range), so it ranks with the other checks.
        """
        if self.check == 'singular':
            return np.inf
        if self.check == 'joint_limit':
            span = self.span if self.span is not None and np.isfinite(self.span) else FULL_TURN
            return 1.0 + abs(self.value - self.limit) / span
        return self.value / self.limit

    @property
    def message(self) -> str:
        """One line: what failed, where and by how much."""
        where = f'{self.run}: '
        if self.check == 'singular':
            return f'{where}no finite command at t = {self.time:.2f} s (singular Jacobian)'
        if self.check == 'joint_limit':
            side, sign = ('upper', '>') if self.value > self.limit else ('lower', '<')
            text = (f'{where}{self.subject} angle at t = {self.time:.2f} s: {self.value:.4g} '
                    f'rad {sign} {self.limit:.4g} rad {side} limit (by '
                    f'{abs(self.value - self.limit):.3g} rad)')
            if self.uncompensated is not None:
                text += f' (c = 0: {self.uncompensated:.4g} rad)'
            return text
        scale, unit = (1e3, 'mm') if self.unit == 'm' else (1.0, self.unit)
        what = {'speed': f'{self.subject} speed', 'acceleration': f'{self.subject} acceleration',
                'position': f'deviation in {self.subject}',
                'segment_step': 'step at a segment point'}[self.check]
        bound = {'segment_step': ', the largest lock jump with c = 0',
                 'position': ' threshold'}.get(self.check, ' limit')
        text = (f'{where}{what} at t = {self.time:.2f} s: {self.value * scale:.3g} {unit} > '
                f'{self.limit * scale:.3g} {unit}{bound}')
        if self.uncompensated is not None and self.check != 'segment_step':
            text += f' (c = 0: {self.uncompensated * scale:.3g} {unit})'
        return text


@dataclass(frozen=True)
class CoefficientCheck:
    """
    Outcome of :func:`check_coefficient`: the worst breach of each check, worst first.

    :ivar violations: empty when every check passes.
    """

    violations: tuple[Violation, ...]

    @property
    def ok(self) -> bool:
        """Every check passed."""
        return not self.violations

    @property
    def reason(self) -> str:
        """Return the worst breach in one line, or ``''``."""
        return self.violations[0].message if self.violations else ''

    @property
    def summary(self) -> str:
        """Every breach (the worst of each check), worst first, on one line."""
        return '; '.join(v.message for v in self.violations)


_AXES = ('x', 'y', 'z')


def check_coefficient(model: ArmModel, path: TaskPath, q0: np.ndarray, sweeps: dict,
                      threshold: np.ndarray, *, uncompensated: dict | None = None
                      ) -> CoefficientCheck:
    """
    Check a c(t) at every step 0..N, for a lock of each joint at every step 1..N.

    Checked, against eq. (12) and (26): in the lock-free run and in each locked run, every
    commanded joint speed (|qd| <= velocity limit), every step of the commands divided by dt
    (acceleration limit; the step at the lock itself is the objective and is not checked,
    as in Section 3.2), every axis of the end-effector deviation (threshold l), every joint
    angle against the position limits (if the arm has any) and a finite command; and at
    every step where c(t) is cut (changes between 0 and non-zero: the
    segment points of eq. 35-37), the step ||qd_{s+1} - qd_s|| of the lock-free run against
    the largest lock jump with c = 0 (a cut may not make a bigger step than any jump it is
    meant to save).

    :param sweeps: {joint index: :class:`SweepResult` of c(t)}, the joints whose lock c(t)
        is meant for; they share the lock-free run.
    :param threshold: l, shape (3,), m.
    :param uncompensated: the same sweeps with c = 0, for the segment-step bound and to
        quote the c = 0 value beside a breach (None: no segment-step check).
    :param q0: start configuration, shape (n,), rad.
    """
    names, dt = model.joint_names, path.dt
    first = next(iter(sweeps.values()))
    zero_free = next(iter(uncompensated.values())) if uncompensated else None
    bound = (min(float(u.jump_norm.max()) for u in uncompensated.values())
             if uncompensated else None)
    found = list(check_run(model, path, first.healthy_qd, first.healthy_deviation,
                           threshold, c=first.c, segment_step_bound=bound,
                           uncompensated=zero_free, q0=q0).violations)
    free_q = joint_angles(q0, first.healthy_qd, dt) if has_position_limits(model) else None
    for k, sweep in sweeps.items():
        if free_q is not None:
            found.extend(_locked_joint_limits(model, path, free_q, sweep, k))
        zero = uncompensated.get(k) if uncompensated else None
        for check, values, limit, unit, subjects, zero_values in (
                ('speed', sweep.max_speed, model.velocity_limit, 'rad/s', names,
                 None if zero is None else zero.max_speed),
                ('acceleration', sweep.max_step / dt, model.acceleration_limit, 'rad/s^2',
                 names, None if zero is None else zero.max_step / dt),
                ('position', sweep.max_deviation, threshold, 'm', _AXES,
                 None if zero is None else zero.max_deviation)):
            ratio = values / limit                                  # (N lock times, n or 3)
            row, j = np.unravel_index(np.argmax(ratio), ratio.shape)
            if not ratio[row, j] > 1.0:
                continue
            f = int(row) + 1
            # The sweep keeps maxima only: rerun that lock to say when the breach happens.
            run = simulate(model, path, q0, sweep.c, locked=(k,), lock_step=f)
            if check == 'speed':                 # qd[f + 1] is the lock command, sent at t_f
                series, offset = np.abs(run.qd[f + 1:, j]), f
            elif check == 'acceleration':
                series, offset = np.abs(np.diff(run.qd[f + 1:, j])), f + 1
            else:
                series, offset = np.abs(run.deviation[:, j]), 0
            found.append(Violation(
                check, f'{names[k]} locked at t_f = {f * dt:.2f} s', subjects[j],
                float((int(np.argmax(series)) + offset) * dt), float(values[row, j]),
                float(limit[j]), unit, None if zero_values is None
                else float(zero_values[row, j])))
        singular = sweep.singular | ~np.isfinite(sweep.jump_norm)
        if singular.any():
            f = int(np.argmax(singular)) + 1
            found.append(Violation('singular', f'{names[k]} locked at t_f = {f * dt:.2f} s',
                                   '', f * dt, np.inf, 0.0, ''))
    worst = {}
    for violation in found:                 # the worst breach of each check
        if (violation.check not in worst
                or violation.ratio > worst[violation.check].ratio):
            worst[violation.check] = violation
    return CoefficientCheck(violations=tuple(sorted(worst.values(), key=lambda v: -v.ratio)))


def check_run(model: ArmModel, path: TaskPath, qd: np.ndarray, deviation: np.ndarray,
              threshold: np.ndarray, *, c: np.ndarray | None = None,
              segment_step_bound: float | None = None, uncompensated=None,
              lock_step: int | None = None, run: str = 'lock-free run',
              q0: np.ndarray | None = None) -> CoefficientCheck:
    """
    Check one run at every step 0..N: eq. (12), eq. (26), joint position limits, finite commands.

    :param qd: qd_s for s = 0..N + 1 (qd_{N+1} the hold), shape (N + 2, n), rad/s.
    :param deviation: p_e - x_d, shape (N + 1, 3), m.
    :param c: c(t_s), shape (N + 1,): where it changes between 0 and non-zero (a segment
        point), the step ||qd_{s+1} - qd_s|| must not exceed ``segment_step_bound`` (rad/s).
    :param uncompensated: a :class:`SweepResult` with c = 0 to quote beside a breach.
    :param lock_step: the step qd_{f+1} - qd_f at this step (the jump at a lock or switch,
        the objective) is left out of the acceleration check.
    :param run: how the messages name the run.
    :param q0: start configuration q_0, shape (n,), rad: the angles q_s (eq. 19) are then
        checked against the arm's position limits (None: not checked).
    """
    found: list[Violation] = []
    dt = path.dt
    bad = ~np.isfinite(qd).all(axis=1)
    if bad.any():
        found.append(Violation('singular', run, '', float((np.argmax(bad) - 1) * dt), np.inf,
                               0.0, ''))
        return CoefficientCheck(violations=tuple(found))
    zero = uncompensated
    steps = np.abs(np.diff(qd, axis=0)) / dt
    if lock_step is not None:
        steps[lock_step] = 0.0
    for check, values, limit, unit, subjects, zero_values in (
            ('speed', np.abs(qd[1:]), model.velocity_limit, 'rad/s', model.joint_names,
             None if zero is None else np.abs(zero.healthy_qd[1:])),
            ('acceleration', steps, model.acceleration_limit, 'rad/s^2', model.joint_names,
             None if zero is None else np.abs(np.diff(zero.healthy_qd, axis=0)) / dt),
            ('position', np.abs(deviation), threshold, 'm', _AXES,
             None if zero is None else np.abs(zero.healthy_deviation))):
        # Row r of every array is the command issued (or the configuration reached) at t_r.
        ratio = values / limit
        r, j = np.unravel_index(np.argmax(ratio), ratio.shape)
        if ratio[r, j] > 1.0:
            found.append(Violation(check, run, subjects[j], float(r * dt),
                                   float(values[r, j]), float(limit[j]), unit,
                                   None if zero_values is None
                                   else float(zero_values[:, j].max())))
    if q0 is not None and has_position_limits(model):
        rows = len(deviation)
        breach = _joint_limit_violation(
            model, joint_angles(q0, qd[:rows + 1], dt), dt, run,
            zero_q=None if zero is None else joint_angles(q0, zero.healthy_qd[:rows + 1], dt))
        if breach is not None:
            found.append(breach)
    if c is not None and segment_step_bound is not None:
        cut = np.flatnonzero(np.diff(np.asarray(c)[:-1] != 0.0))
        norms = np.linalg.norm(np.diff(qd, axis=0), axis=1)
        for s in cut + 1:                 # qd_{s+1} is the first command on the far side
            if norms[s] > segment_step_bound:
                found.append(Violation('segment_step', run, '', float(s * dt),
                                       float(norms[s]), segment_step_bound, 'rad/s'))
    return CoefficientCheck(violations=tuple(sorted(found, key=lambda v: -v.ratio)))


def has_position_limits(model: ArmModel) -> bool:
    """Return True if any joint of ``model`` has a finite position limit."""
    return bool(np.isfinite(model.position_lower).any()
                or np.isfinite(model.position_upper).any())


def joint_angles(q0: np.ndarray, qd: np.ndarray, dt: float) -> np.ndarray:
    """
    Return the angles of a run, q_s = q_0 + dt (qd_1 + ... + qd_s) (eq. 19), s = 0..S - 1.

    :param q0: q_0, shape (n,), rad.
    :param qd: qd_0..qd_S (qd_0 and any later rows unused), shape (S + 1, n) or longer, rad/s.
    :param dt: control interval, s.
    :return: shape (S, n), rad, for S = len(qd) - 1.
    """
    q0 = np.asarray(q0, dtype=float)
    return np.vstack([q0[None], q0 + dt * np.cumsum(qd[1:-1], axis=0)])


def _joint_limit_violation(model: ArmModel, q: np.ndarray, dt: float, run: str, *,
                           first_step: int = 0, zero_q: np.ndarray | None = None
                           ) -> Violation | None:
    """
    Return the worst joint angle outside [lower, upper], or None.

    :param q: angles, row r at t = (first_step + r) dt, shape (R, n), rad (nan rows skipped).
    :param zero_q: the same run's angles with c = 0, to quote beside the breach.
    """
    lower, upper = model.position_lower, model.position_upper
    span = upper - lower
    with np.errstate(invalid='ignore'):
        excess = np.fmax(q - upper, lower - q)            # rad, > 0 outside the range
        excess = np.where(np.isnan(excess), -np.inf, excess)
    scaled = excess / np.where(np.isfinite(span), span, FULL_TURN)
    r, j = np.unravel_index(np.argmax(scaled), scaled.shape)
    if not excess[r, j] > 0.0:
        return None
    value = float(q[r, j])
    above = value > upper[j]
    zero = None
    if zero_q is not None:
        zero = float(zero_q[:, j].max() if above else zero_q[:, j].min())
    return Violation('joint_limit', run, model.joint_names[j], float((first_step + r) * dt),
                     value, float(upper[j] if above else lower[j]), 'rad', zero,
                     span=float(span[j]))


def _locked_joint_limits(model: ArmModel, path: TaskPath, free_q: np.ndarray, sweep,
                         k: int) -> list[Violation]:
    """
    Return the worst joint-limit breach of the runs with joint ``k`` locked at steps 1..N.

    The sweep keeps maxima only. A run locked at f moves each joint by at most
    (N - f) dt max |qd| after q_f, so only the lock steps where that bound leaves the range
    are rerun (batched, with their angles recorded).

    :param free_q: angles of the lock-free run, shape (N + 1, n), rad.
    :param sweep: the :class:`SweepResult` of joint ``k``.
    """
    n_steps, dt = path.n_steps, path.dt
    steps = np.arange(1, n_steps + 1)
    q_lock = free_q[steps]
    with np.errstate(invalid='ignore'):
        travel = sweep.max_speed * ((n_steps - steps) * dt)[:, None]
        inside = ((q_lock - travel >= model.position_lower)
                  & (q_lock + travel <= model.position_upper)).all(axis=1)
    flagged = steps[~inside]
    if not flagged.size:
        return []
    table = np.repeat(function_table(sweep.c, path), len(flagged), axis=0)
    runs = locked_runs(model, path, free_q[flagged], flagged,
                       healthy_mask(model.n_joints, (k,)), table, record=True)
    worst = None
    for f, q in zip(flagged.tolist(), runs.q):
        breach = _joint_limit_violation(
            model, q[f:], dt, f'{model.joint_names[k]} locked at t_f = {f * dt:.2f} s',
            first_step=f)
        if breach is not None and (worst is None or breach.ratio > worst.ratio):
            worst = breach
    return [] if worst is None else [worst]
