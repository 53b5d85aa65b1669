"""
The checks a c(t) must pass before precompute writes it, and those of any single run.

A c(t) is checked at every step s = 0..N and for a lock of each joint it is made for at every
step 1..N (:func:`check_coefficient`); one run, lock-free or locked, with :func:`check_run`.
Checked against eq. (12) (joint speed |qd| <= the velocity limit, command step / dt <= the
acceleration limit, except the step at the lock itself, which is the objective of eq. 14, as
in Section 3.2), eq. (26) (every axis of the end-effector deviation within l), a finite
command, and the step at every segment point of a cut c(t) (eq. 35-37) against the largest
lock jump with c = 0. Each failed check is reported at its worst as a :class:`Violation`
whose ``message`` says in one line what failed, where and by how much.
"""

from dataclasses import dataclass

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.path import TaskPath
from fault_tolerant_planner.core.trajectory import simulate
import numpy as np


@dataclass(frozen=True)
class Violation:
    """
    The worst breach of one check of a c(t), where it happens and by how much.

    :ivar check: ``'speed'`` (eq. 12, g_1), ``'acceleration'`` (eq. 12, g_2), ``'position'``
        (eq. 26), ``'singular'`` (no finite command) or ``'segment_step'`` (the step of a
        lock-free run where c(t) is cut, against the largest lock jump with c = 0).
    :ivar run: ``'lock-free run'`` or ``'<joint> locked at t_f = ... s'``.
    :ivar subject: the joint (speed, acceleration) or axis (position) concerned, or ``''``.
    :ivar time: t of the command (or of the configuration, for a deviation), s.
    :ivar value: the breaching value; :ivar limit: the bound it breaks (``unit``).
    :ivar uncompensated: the same quantity with c = 0, if known.
    """

    check: str
    run: str
    subject: str
    time: float
    value: float
    limit: float
    unit: str
    uncompensated: float | None = None

    @property
    def ratio(self) -> float:
        """Return value / limit (inf for a singular run)."""
        return np.inf if self.check == 'singular' else self.value / self.limit

    @property
    def message(self) -> str:
        """One line: what failed, where and by how much."""
        where = f'{self.run}: '
        if self.check == 'singular':
            return f'{where}no finite command at t = {self.time:.2f} s (singular Jacobian)'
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
    as in Section 3.2), every axis of the end-effector deviation (threshold l) and a finite
    command; and at every step where c(t) is cut (changes between 0 and non-zero: the
    segment points of eq. 35-37), the step ||qd_{s+1} - qd_s|| of the lock-free run against
    the largest lock jump with c = 0 (a cut may not make a bigger step than any jump it is
    meant to save).

    :param sweeps: {joint index: :class:`SweepResult` of c(t)}, the joints whose lock c(t)
        is meant for; they share the lock-free run.
    :param threshold: l, shape (3,), m.
    :param uncompensated: the same sweeps with c = 0, for the segment-step bound and to
        quote the c = 0 value beside a breach (None: no segment-step check).
    """
    names, dt = model.joint_names, path.dt
    first = next(iter(sweeps.values()))
    zero_free = next(iter(uncompensated.values())) if uncompensated else None
    bound = (min(float(u.jump_norm.max()) for u in uncompensated.values())
             if uncompensated else None)
    found = list(check_run(model, path, first.healthy_qd, first.healthy_deviation,
                           threshold, c=first.c, segment_step_bound=bound,
                           uncompensated=zero_free).violations)
    for k, sweep in sweeps.items():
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
              lock_step: int | None = None, run: str = 'lock-free run') -> CoefficientCheck:
    """
    Check one run at every step 0..N: eq. (12), eq. (26), finite commands.

    :param qd: qd_s for s = 0..N + 1 (qd_{N+1} the hold), shape (N + 2, n), rad/s.
    :param deviation: p_e - x_d, shape (N + 1, 3), m.
    :param c: c(t_s), shape (N + 1,): where it changes between 0 and non-zero (a segment
        point), the step ||qd_{s+1} - qd_s|| must not exceed ``segment_step_bound`` (rad/s).
    :param uncompensated: a :class:`SweepResult` with c = 0 to quote beside a breach.
    :param lock_step: the step qd_{f+1} - qd_f at this step (the jump at a lock or switch,
        the objective) is left out of the acceleration check.
    :param run: how the messages name the run.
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
    if c is not None and segment_step_bound is not None:
        cut = np.flatnonzero(np.diff(np.asarray(c)[:-1] != 0.0))
        norms = np.linalg.norm(np.diff(qd, axis=0), axis=1)
        for s in cut + 1:                 # qd_{s+1} is the first command on the far side
            if norms[s] > segment_step_bound:
                found.append(Violation('segment_step', run, '', float(s * dt),
                                       float(norms[s]), segment_step_bound, 'rad/s'))
    return CoefficientCheck(violations=tuple(sorted(found, key=lambda v: -v.ratio)))
