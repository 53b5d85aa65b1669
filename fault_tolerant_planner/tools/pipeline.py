"""
The offline pipeline on a scenario: known-t_f search, sampling, fit, sweep, precompute.

:func:`precompute` makes a c(t) file (the paper's method or the direct one), checks it and
writes it only if it passes; ``ftplanner precompute`` is a thin shell over it.
"""

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from enum import Enum
from pathlib import Path

from fault_tolerant_planner.core.coefficient_file import (
    ANY_JOINT, coefficient_file_data, direct_file_data, write_coefficient_file)
from fault_tolerant_planner.core.direct_fit import DirectFit, fit_direct
from fault_tolerant_planner.core.errors import PlannerError
from fault_tolerant_planner.core.fitting import Fit, fit_coefficient_function
from fault_tolerant_planner.core.kinematics import position_jacobian
from fault_tolerant_planner.core.methods import FILE_METHODS, Method, Objective
from fault_tolerant_planner.core.optimizer import ConstantCResult, optimize_constant_c
from fault_tolerant_planner.core.sampling import sample_lock_steps, sample_optimal_c, SampleSet
from fault_tolerant_planner.core.scenario import Scenario
from fault_tolerant_planner.core.sweep import lock_sweep, SweepResult
from fault_tolerant_planner.core.trajectory import simulate, Trajectory
from fault_tolerant_planner.core.verification import check_coefficient
import numpy as np

Progress = Callable[[str, float], None]


def _silent(stage: str, fraction: float) -> None:
    """Progress callback that reports nothing."""


def known_lock(scenario: Scenario, *, refine: bool = True) -> tuple[ConstantCResult,
                                                                    Trajectory, Trajectory]:
    """Section 4.2: optimal constant c at the scenario's lock time, and both runs."""
    path = scenario.path()
    locked = (scenario.lock_index,)
    result = optimize_constant_c(scenario.arm, path, scenario.start_configuration, locked,
                                 scenario.lock_step, scenario.c_search.grid(),
                                 scenario.position_threshold, refine=refine)
    before = simulate(scenario.arm, path, scenario.start_configuration, 0.0, locked=locked,
                      lock_step=scenario.lock_step)
    after = simulate(scenario.arm, path, scenario.start_configuration, result.c,
                     locked=locked, lock_step=scenario.lock_step)
    return result, before, after


@dataclass(frozen=True)
class UnknownLock:
    """Sections 4.3-4.4: samples, fit and the sweeps with c = 0 and with c_k(t)."""

    samples: SampleSet
    fit: Fit
    sweep_before: SweepResult
    sweep_after: SweepResult


class NoFit(PlannerError, ValueError):
    """No sampled lock time has a feasible non-zero optimum to fit c_k(t) to."""

    def __init__(self, message: str, samples: SampleSet) -> None:
        super().__init__(message)
        self.samples = samples


def unknown_lock(scenario: Scenario, *, progress: Progress = _silent) -> UnknownLock:
    """
    Sample the optimal c at m lock times, fit c_k(t), and verify it at every step.

    :raises NoFit: no sample to fit (it carries the samples, whose ``reason`` says why).
    """
    path = scenario.path()
    locked = (scenario.lock_index,)
    q0 = scenario.start_configuration
    progress('sampling optimal c', 0.0)
    steps = sample_lock_steps(path.n_steps, scenario.sampling.failure_times)
    samples = sample_optimal_c(scenario.arm, path, q0, locked, steps,
                               scenario.c_search.grid(), scenario.position_threshold)
    progress('fitting c_k(t)', 0.6)
    try:
        fit = fit_coefficient_function(samples, t0=0.0, te=path.duration,
                                       order=scenario.sampling.polynomial_order,
                                       threshold=scenario.sampling.fit_threshold)
    except ValueError as exc:
        raise NoFit(str(exc), samples) from None
    progress('verification sweep', 0.7)
    before = lock_sweep(scenario.arm, path, q0, np.zeros(path.n_steps + 1), locked)
    after = lock_sweep(scenario.arm, path, q0, fit.function(path.times), locked)
    progress('done', 1.0)
    return UnknownLock(samples=samples, fit=fit, sweep_before=before, sweep_after=after)


def recoverable_joints(scenario: Scenario) -> tuple[list[int], dict[int, str], dict]:
    """
    Find the joints whose uncompensated lock passes every check, and why each other does not.

    A lock that already breaks eq. (12) or drives the end-effector beyond l with c = 0 (an
    elbow joint of this arm) is one no choice of c(t) can be trusted to rescue; an
    unknown-joint c(t) leaves it out.

    :return: indices of the recoverable joints, {index: one-line reason} of the others, and
        {index: SweepResult with c = 0} of every joint.
    """
    path = scenario.path()
    zero = np.zeros(path.n_steps + 1)
    good, bad, sweeps = [], {}, {}
    for k in range(scenario.arm.n_joints):
        sweeps[k] = lock_sweep(scenario.arm, path, scenario.start_configuration, zero, (k,))
        check = check_coefficient(scenario.arm, path, scenario.start_configuration,
                                  {k: sweeps[k]}, scenario.position_threshold)
        if check.ok:
            good.append(k)
        else:
            bad[k] = check.reason
    return good, bad, sweeps


def direct_lock(scenario: Scenario, joints: list[int], *, weights: np.ndarray | None = None,
                degree: int = 6, objective: Objective = Objective.MEAN,
                uncompensated: dict | None = None) -> DirectFit:
    """Optimise c(t) directly for the mean (or worst) jump over every lock time, checked."""
    return fit_direct(scenario.arm, scenario.path(), scenario.start_configuration, joints,
                      joint_weights=weights, degree=degree,
                      threshold=scenario.position_threshold, objective=objective,
                      uncompensated=uncompensated)


class Status(Enum):
    """Outcome of :func:`precompute`; each has its own exit code in ``ftplanner``."""

    OK = 'ok'                          # verified and better than c = 0: written
    INFEASIBLE = 'infeasible'          # no c(t) that passes the checks
    NO_GAIN = 'no_gain'                # it passes, but does not beat c = 0
    NOT_CONVERGED = 'not_converged'    # the direct method's iteration did not converge


@dataclass(frozen=True)
class PrecomputeResult:
    """
    What :func:`precompute` made, whether it may be used, and why not.

    :ivar status: see :class:`Status`.  :ivar reason: one line, ``''`` when OK.
    :ivar method: :class:`methods.Method` (paper or direct).  :ivar joint: the joint asked
        for, or ``any``.
    :ivar joints: the joints the c(t) was made and checked for.
    :ivar joints_left_out: for ``any``, the joints left out, {name: reason}.
    :ivar verification: per joint (the paper method: one), average and max jump with c = 0
        and with c(t), reductions, the largest lock-free step (rad/s).
    :ivar data: the file mapping (None when nothing was made).
    :ivar written: the file written, or None.
    :ivar summary: one line on the c(t) made.
    """

    status: Status
    reason: str
    method: Method
    joint: str
    joints: list[str] = field(default_factory=list)
    joints_left_out: dict[str, str] = field(default_factory=dict)
    verification: dict = field(default_factory=dict)
    data: dict | None = None
    written: Path | None = None
    summary: str = ''

    @property
    def success(self) -> bool:
        """Tell whether the c(t) passed every check and beats c = 0."""
        return self.status is Status.OK


def precompute(scenario: Scenario, *, joint: str | None = None,
               method: Method = Method.PAPER, degree: int = 6,
               objective: Objective = Objective.MEAN,
               weights: dict[str, float] | None = None, out: str | Path | None = None,
               allow_no_gain: bool = False, progress: Progress = _silent) -> PrecomputeResult:
    """
    Make c(t) for a lock of ``joint``, check it, and write it to ``out`` if it passes.

    The c(t) is checked at every step 0..N and for a lock at every step 1..N of each
    joint it is made for (:func:`verification.check_coefficient`: joint speed and acceleration
    of the lock-free and of each locked run, eq. 12; the position threshold, eq. 26; the step
    at every segment point) and must beat c = 0 on the objective it reports (the mean jump;
    with ``Objective.MAX`` the worst jump; for ``any`` the weighted mean or worst of the
    joints considered, and no joint's mean jump may grow), by at least :data:`MIN_GAIN`.
    Nothing is written otherwise, except a no-gain c(t) with ``allow_no_gain``, marked
    ``no_gain: true`` in the file.

    :param joint: joint name, ``'any'`` (direct method) or None (the scenario's lock joint).
    :param method: ``Method.PAPER`` (Section 3.3: samples, fit, segment points) or
        ``Method.DIRECT`` (the plain words ``'paper'``, ``'direct'`` also do).
    :param degree: Bernstein degree (direct).  :param objective: ``Objective.MEAN`` or
        ``Objective.MAX`` (direct; ``'mean'``, ``'max'`` also do).
    :param weights: {joint name: weight} for ``any`` (default: 1 / uncompensated mean jump).
    :param out: file to write (None: write nothing).
    :raises PlannerError: a request that cannot be made (unknown joint or weight name,
        ``any`` with the paper method).
    """
    if method not in FILE_METHODS:
        raise PlannerError(f"method must be 'paper' or 'direct', got {method!r}")
    method = Method(method)
    joint = joint or scenario.lock_joint
    if joint == ANY_JOINT and method == Method.PAPER:
        raise PlannerError('--joint any needs --method direct (the paper fits one joint)')
    if method == Method.PAPER and objective != Objective.MEAN:
        raise PlannerError('the paper method minimises the jump at each sampled lock time: '
                           'objective max needs --method direct')
    names = scenario.arm.joint_names
    if joint != ANY_JOINT:
        joint = names[scenario.arm.joint_index(joint)]
        scenario = replace(scenario, lock_joint=joint)
    if method == Method.PAPER:
        result = _precompute_paper(scenario, progress)
    else:
        result = _precompute_direct(scenario, joint, degree=degree, objective=objective,
                                    weights=weights)
    if result.status is Status.NO_GAIN and joint != ANY_JOINT:
        k = scenario.arm.joint_index(joint)
        if _moves_nothing(scenario, k):
            result = replace(result, reason=f'{result.reason} ({joint} does not move the '
                             'end-effector position: its lock changes no command, and its '
                             '"jump" is the step the lock-free run makes anyway)')
    writable = result.status is Status.OK or (
        result.status is Status.NO_GAIN and allow_no_gain)
    if out is not None and writable and result.data is not None:
        data = dict(result.data)
        if result.status is Status.NO_GAIN:
            data['no_gain'] = True
            data['no_gain_reason'] = result.reason
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        write_coefficient_file(out, data)
        result = replace(result, data=data, written=Path(out))
    return result


def _moves_nothing(scenario: Scenario, k: int) -> bool:
    """Tell whether the column of joint k in the position Jacobian vanishes at the start."""
    jacobian = position_jacobian(scenario.arm, scenario.start_configuration)
    return bool(np.linalg.norm(jacobian[:, k]) <= 1e-9 * np.linalg.norm(jacobian))


def _figures(before: SweepResult, after: SweepResult) -> dict:
    """Average and max jump with c = 0 and with c(t), reductions, lock-free step, rad/s."""
    return {'avg_jump_before': before.average_jump, 'avg_jump_after': after.average_jump,
            'reduction': 1.0 - after.average_jump / before.average_jump,
            'max_jump_before': float(before.jump_norm.max()),
            'max_jump_after': float(after.jump_norm.max()),
            'max_reduction': 1.0 - float(after.jump_norm.max() / before.jump_norm.max()),
            'healthy_max_step_change': after.healthy_max_step}


MIN_GAIN = 1e-3   # c(t) must beat c = 0 on its objective by at least 0.1 %


def _gain_failure(before: dict, after: dict, weights: dict, objective: Objective) -> str:
    """
    Why c(t) does not beat c = 0 on its objective by :data:`MIN_GAIN`, or ``''``.

    :param before: {joint name: SweepResult with c = 0}; :param after: with c(t).
    """
    def value(sweeps: dict) -> float:
        if objective == Objective.MAX:
            return max(weights[n] * float(sweeps[n].jump_norm.max()) for n in sweeps)
        return sum(weights[n] * sweeps[n].average_jump for n in sweeps) / sum(weights.values())
    label = 'worst' if objective == Objective.MAX else 'mean'
    if len(before) > 1:
        label = f'weighted {label}'
    zero, made = value(before), value(after)
    if not made < (1.0 - MIN_GAIN) * zero:
        return (f'no gain: {label} jump {made:.4g} with c(t) against {zero:.4g} with c = 0 '
                f'({1 - made / zero:+.1%})')
    for name in before:
        if len(before) > 1 and after[name].average_jump > before[name].average_jump:
            return (f'no gain for {name}: mean jump {after[name].average_jump:.4g} rad/s with '
                    f'c(t) > {before[name].average_jump:.4g} rad/s with c = 0 '
                    f'({1 - after[name].average_jump / before[name].average_jump:+.1%})')
    return ''


def _precompute_paper(scenario: Scenario, progress: Progress) -> PrecomputeResult:
    """Section 3.3 (samples, fit, segment points), checked."""
    k, joint = scenario.lock_index, scenario.lock_joint
    common = {'method': Method.PAPER, 'joint': joint, 'joints': [joint]}
    path = scenario.path()
    try:
        sample_lock_steps(path.n_steps, scenario.sampling.failure_times)
    except ValueError as exc:
        return PrecomputeResult(Status.INFEASIBLE, f'sampling.failure_times: {exc}', **common)
    try:
        unknown = unknown_lock(scenario, progress=progress)
    except NoFit as exc:
        zero = lock_sweep(scenario.arm, path, scenario.start_configuration,
                          np.zeros(path.n_steps + 1), (k,))
        check = check_coefficient(scenario.arm, path, scenario.start_configuration,
                                  {k: zero}, scenario.position_threshold)
        why = exc.samples.reason or 'the best feasible c is 0 at every sampled lock time'
        if check.ok:
            return PrecomputeResult(Status.NO_GAIN, f'no gain: {why}', **common)
        return PrecomputeResult(Status.INFEASIBLE, f'no c_k(t) to fit ({why}); with c = 0: '
                                f'{check.reason}', **common)
    figures = _figures(unknown.sweep_before, unknown.sweep_after)
    check = check_coefficient(scenario.arm, path, scenario.start_configuration,
                              {k: unknown.sweep_after}, scenario.position_threshold,
                              uncompensated={k: unknown.sweep_before})
    verification = {**figures, 'checks_passed': check.ok,
                    'lock_times_checked': int(path.n_steps)}
    data = coefficient_file_data(scenario, unknown.samples, unknown.fit,
                                 verification=verification)
    segments = unknown.fit.function.segments
    summary = (f'order {unknown.fit.order}, segments {segments[0]:.2f}-{segments[1]:.2f} s, '
               f'average jump {figures["avg_jump_before"]:.4e} -> '
               f'{figures["avg_jump_after"]:.4e} rad/s ({figures["reduction"]:.1%} less)')
    common.update(verification={joint: figures}, data=data, summary=summary)
    if not check.ok:
        return PrecomputeResult(Status.INFEASIBLE, check.reason, **common)
    gain = _gain_failure({joint: unknown.sweep_before}, {joint: unknown.sweep_after},
                         {joint: 1.0}, Objective.MEAN)
    return PrecomputeResult(Status.NO_GAIN if gain else Status.OK, gain, **common)


def _precompute_direct(scenario: Scenario, joint: str, *, degree: int, objective: Objective,
                       weights: dict[str, float] | None) -> PrecomputeResult:
    """c(t) optimised for eq. (30), checked."""
    names = scenario.arm.joint_names
    left_out = {}
    if joint == ANY_JOINT:
        joints, bad, zero_sweeps = recoverable_joints(scenario)
        left_out = {names[k]: reason for k, reason in bad.items()}
        if not joints:
            return PrecomputeResult(Status.INFEASIBLE, 'no joint whose lock passes the checks '
                                    'with c = 0', Method.DIRECT, joint,
                                    joints_left_out=left_out)
    else:
        joints, zero_sweeps = [scenario.arm.joint_index(joint)], None
    considered = [names[k] for k in joints]
    if weights is not None:
        unknown = sorted(set(weights) - set(considered))
        if unknown:
            raise PlannerError(f'weights: {unknown} not among the joints considered '
                               f'{considered}')
        weights = np.array([float(weights.get(name, 0.0)) for name in considered])
    fit = direct_lock(scenario, joints, weights=weights, degree=degree, objective=objective,
                      uncompensated=zero_sweeps)
    figures = {names[k]: _figures(fit.uncompensated[k], fit.sweeps[k]) for k in joints}
    passed = fit.check is not None and fit.check.ok
    verification = {name: {**row, 'checks_passed': passed,
                           'lock_times_checked': int(scenario.path().n_steps)}
                    for name, row in figures.items()}
    data = direct_file_data(scenario, fit, locked_joint=joint, joints=considered,
                            verification=verification)
    if left_out:
        data['joints_left_out'] = list(left_out)
    summary = ', '.join(f'{name} {row["reduction"]:.1%}' for name, row in figures.items())
    common = {'method': Method.DIRECT, 'joint': joint, 'joints': considered,
              'joints_left_out': left_out, 'verification': figures, 'data': data,
              'summary': summary}
    if not passed:
        return PrecomputeResult(Status.INFEASIBLE, fit.reason, **common)
    if not fit.converged:
        return PrecomputeResult(Status.NOT_CONVERGED, fit.reason, **common)
    gain = _gain_failure({names[k]: fit.uncompensated[k] for k in joints},
                         {names[k]: fit.sweeps[k] for k in joints},
                         dict(zip(considered, fit.joint_weights.tolist())), objective)
    return PrecomputeResult(Status.NO_GAIN if gain else Status.OK, gain, **common)
