"""
Every compensation method on one task, for a lock of any candidate joint at every step.

:func:`evaluate_run` gives the figures of a lock-free run with its after-lock rule (a c(t)
table, or c = 0 for a null-space policy): for each candidate joint k a lock at every step
f = 1..N (:func:`sweep.sweep_of_run`), the jumps of eq. (14), the checks precompute makes
(:func:`verification.check_coefficient`: eq. 12 for the lock-free and every locked run, the
threshold of eq. 26, joint limits, the segment step) and the lowest manipulability of the
lock-free run. Jumps are summarised over the candidates, weighted, and the lock steps: the
mean (the expected jump of a lock at a uniformly random step) and the worst.

:func:`search_policy` picks the :class:`null_space.NullSpacePolicy` (risk kappa and share)
with the lowest value of an objective on a grid, evaluated on the jumps alone, then verifies
the best ones in order: the first that passes every check and beats c = 0 on the objective by
:data:`MIN_GAIN` is the result; if none does, c = 0 is (and the result says why).

Objectives: ``mean`` (expected jump), ``worst`` (largest jump), ``balanced``
(mean / mean_0 + worst / worst_0: both relative to c = 0, equally).
"""

from dataclasses import dataclass, field, replace
import time

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.null_space import NullSpacePolicy, policy_run
from fault_tolerant_planner.core.path import TaskPath
from fault_tolerant_planner.core.resolved_rate import rate_terms
from fault_tolerant_planner.core.sweep import (
    free_run, FreeRun, lock_commands_of_run, sweep_of_run)
from fault_tolerant_planner.core.verification import (
    check_coefficient, check_run, CoefficientCheck)
import numpy as np

OBJECTIVES = ('mean', 'worst', 'balanced')
RISKS = (0.0, 1.0, 3.0, 10.0, 30.0, 100.0, 1000.0)
SHARES = (0.25, 0.5, 0.75, 1.0)
MIN_GAIN = 1e-3      # as precompute: beat c = 0 on the objective by 0.1 %
LOCK_FREE = 'lock-free run'   # how :mod:`verification` names the run without a lock


@dataclass(frozen=True)
class RunFigures:
    """
    What a method gives on the task for a lock of each candidate at every step.

    :ivar name: the method's words.
    :ivar mean_jump: weighted mean over candidates of the mean jump over lock steps, rad/s.
    :ivar worst_jump: the largest jump of any candidate at any step, rad/s.
    :ivar mean_per_joint: mean jump per candidate, shape (K,), rad/s.
    :ivar mean_added_jump: like ``mean_jump`` for the jump the lock adds,
        ~qd_{f+1} - qd_{f+1} (the lock-free run's own next command; eq. 14 also counts the
        step qd_{f+1} - qd_f the run makes without a lock), rad/s.
    :ivar worst_added_jump: the largest of those, rad/s.
    :ivar check: the checks of every run (None if not verified).
    :ivar min_manipulability: lowest w of the lock-free run, m^3.
    :ivar planning_time_s: time to make the method (search and checks), s.
    :ivar sweeps: {candidate: :class:`SweepResult`} (None if not verified).
    :ivar policy: the null-space policy, or None for a c(t) method.
    :ivar fallback: why c = 0 stands in for a policy that was searched for, or ``''``.
    :ivar zero_check: the checks of c = 0 on the same candidates: a breach c = 0 makes as
        well, no larger, does not make the method infeasible (None: every check must pass).
    :ivar run: the lock-free run evaluated, and :ivar w: its manipulability (N + 1,), m^3,
        kept so that figures made without checks can be verified without a rerun.
    """

    name: str
    mean_jump: float
    worst_jump: float
    mean_per_joint: np.ndarray
    mean_added_jump: float
    worst_added_jump: float
    check: CoefficientCheck | None
    min_manipulability: float
    planning_time_s: float = 0.0
    sweeps: dict | None = field(default=None, repr=False)
    policy: NullSpacePolicy | None = None
    fallback: str = ''
    zero_check: CoefficientCheck | None = field(default=None, repr=False)
    run: FreeRun | None = field(default=None, repr=False)
    w: np.ndarray | None = field(default=None, repr=False)

    @property
    def new_breaches(self) -> list:
        """
        List the breaches c = 0 does not make, or makes smaller (all, without c = 0).

        Breaches are compared per check and per kind of run: one in the lock-free run is
        only shared if c = 0's lock-free run makes it too.
        """
        if self.check is None:
            return []

        def key(violation) -> tuple[str, bool]:
            return violation.check, violation.run == LOCK_FREE

        zero = {} if self.zero_check is None else {
            key(v): v.ratio for v in self.zero_check.violations}
        return [v for v in self.check.violations
                if v.ratio > zero.get(key(v), 0.0) * (1.0 + 1e-9)]

    @property
    def feasible(self) -> bool:
        """Every check passed, or broken only where c = 0 breaks it, no more (not verified: no)."""
        return self.check is not None and not self.new_breaches

    @property
    def reason(self) -> str:
        """Why it is not feasible, or the breaches it shares with c = 0; ``''`` if none."""
        if self.check is None:
            return 'not verified'
        new = self.new_breaches
        if new:
            return new[0].message
        if self.check.violations:
            return f'as c = 0, no more: {self.check.violations[0].message}'
        return ''

    def objective(self, objective: str, zero: 'RunFigures') -> float:
        """Value of ``objective`` (:data:`OBJECTIVES`); relative to ``zero`` for balanced."""
        if objective == 'mean':
            return self.mean_jump
        if objective == 'worst':
            return self.worst_jump
        if objective == 'balanced':
            return self.mean_jump / zero.mean_jump + self.worst_jump / zero.worst_jump
        raise ValueError(f'objective must be one of {OBJECTIVES}, got {objective!r}')


def _summary(jumps: np.ndarray, weights: np.ndarray) -> tuple[float, float, np.ndarray]:
    """Return weighted mean, worst and per-candidate mean of jump norms (K, N)."""
    per_joint = jumps.mean(axis=1)
    return float(weights @ per_joint), float(jumps.max()), per_joint


def evaluate_run(model: ArmModel, path: TaskPath, q0: np.ndarray, run: FreeRun,
                 candidates: tuple[int, ...], weights: np.ndarray, threshold: np.ndarray, *,
                 name: str, uncompensated: dict | None = None, verify: bool = True,
                 w: np.ndarray | None = None, policy: NullSpacePolicy | None = None,
                 zero_check: CoefficientCheck | None = None) -> RunFigures:
    """
    Evaluate one lock-free run (a batch of one) for a lock of each candidate at every step.

    :param run: the run and its after-lock c(t) (``run.c``; zeros for a policy).
    :param weights: weight per candidate, shape (K,), sum 1.
    :param threshold: l of eq. (26), shape (3,), m.
    :param uncompensated: {k: c = 0 sweep}, for the segment-step check and quotes.
    :param verify: make the sweeps and checks (else the jumps alone, cheaper).
    :param w: manipulability along the run, shape (N + 1,), m^3 (None: computed).
    :param zero_check: the checks of c = 0 (see :class:`RunFigures`).
    """
    weights = np.asarray(weights, dtype=float)
    if w is None:
        w = rate_terms(model, run.q[0], path.velocity, np.ones(model.n_joints, bool)).w
    sweeps, check = None, None
    if verify:
        sweeps = {k: sweep_of_run(model, path, run, (k,)) for k in candidates}
        jumps = np.array([sweeps[k].jump for k in candidates])
        check = check_coefficient(model, path, q0, sweeps, threshold,
                                  uncompensated=uncompensated)
        # check_coefficient keeps the worst breach of each check over every run; the
        # lock-free run's own are kept too, so that one is never hidden behind a locked run's.
        first = sweeps[candidates[0]]
        free = check_run(model, path, first.healthy_qd, first.healthy_deviation, threshold,
                         q0=q0).violations
        check = CoefficientCheck(violations=tuple(sorted(
            set(check.violations) | set(free), key=lambda v: -v.ratio)))
    else:
        jumps = np.array([lock_commands_of_run(model, path, run, (k,))[0] - run.qd[0, 1:]
                          for k in candidates])
    # The lock-free run's own step at each lock step f: qd_{f+1} - qd_f (qd_{N+1} = 0).
    held = np.vstack([run.qd[0], np.zeros((1, model.n_joints))])
    added = jumps - (held[2:] - held[1:-1])
    mean, worst, per_joint = _summary(np.linalg.norm(jumps, axis=-1), weights)
    mean_added, worst_added, _ = _summary(np.linalg.norm(added, axis=-1), weights)
    lowest = float(np.min(w)) if np.isfinite(w).all() else float('nan')
    return RunFigures(name=name, mean_jump=mean, worst_jump=worst, mean_per_joint=per_joint,
                      mean_added_jump=mean_added, worst_added_jump=worst_added, check=check,
                      min_manipulability=lowest, sweeps=sweeps, policy=policy,
                      zero_check=zero_check, run=run, w=w)


def evaluate_zero(model: ArmModel, path: TaskPath, q0: np.ndarray,
                  candidates: tuple[int, ...], weights: np.ndarray, threshold: np.ndarray
                  ) -> RunFigures:
    """Evaluate c = 0 (the min-norm command all along, then the reduced one)."""
    run = free_run(model, path, q0, np.zeros(path.n_steps + 1))
    figures = evaluate_run(model, path, q0, run, candidates, weights, threshold, name='c0')
    return replace(figures, zero_check=figures.check)


def evaluate_policy(model: ArmModel, path: TaskPath, q0: np.ndarray, policy: NullSpacePolicy,
                    threshold: np.ndarray, *, zero: RunFigures | None = None,
                    verify: bool = True, name: str | None = None) -> RunFigures:
    """Run and evaluate a null-space policy for a lock of each of its candidates."""
    made = policy_run(model, path, q0, policy)
    return evaluate_run(model, path, q0, made.run, policy.candidates, policy.weights,
                        threshold, name=name or policy.name,
                        uncompensated=None if zero is None else zero.sweeps, verify=verify,
                        w=made.w, policy=policy,
                        zero_check=None if zero is None else zero.check)


def policy_grid(candidates: tuple[int, ...], weights: np.ndarray
                ) -> list[NullSpacePolicy]:
    """Return the policies :func:`search_policy` tries: risks x shares (shares alone for one)."""
    risks = (0.0,) if len(candidates) == 1 else RISKS
    return [NullSpacePolicy(candidates=candidates, weights=weights, risk=risk, share=share)
            for risk in risks for share in SHARES]


def try_policies(model: ArmModel, path: TaskPath, q0: np.ndarray,
                 policies: list[NullSpacePolicy], threshold: np.ndarray) -> list[RunFigures]:
    """Evaluate ``policies`` on their jumps alone (no checks), for :func:`search_policy`."""
    return [evaluate_policy(model, path, q0, policy, threshold, verify=False)
            for policy in policies]


def search_policy(model: ArmModel, path: TaskPath, q0: np.ndarray,
                  candidates: tuple[int, ...], weights: np.ndarray, threshold: np.ndarray,
                  objective: str, *, zero: RunFigures | None = None,
                  policies: list[NullSpacePolicy] | None = None,
                  tried: list[RunFigures] | None = None) -> RunFigures:
    """
    Return the best verified policy for ``objective``, or c = 0 with the reason.

    :param zero: the c = 0 figures (verified), if already made.
    :param policies: the policies to try (default :func:`policy_grid`).
    :param tried: their figures from :func:`try_policies`, if already made.
    :return: the figures of the chosen policy (``policy`` set), or of c = 0 (``policy``
        None, ``name`` 'c0') with ``check`` naming why no policy was kept.
    """
    started = time.perf_counter()
    if objective not in OBJECTIVES:
        raise ValueError(f'objective must be one of {OBJECTIVES}, got {objective!r}')
    if zero is None:
        zero = evaluate_zero(model, path, q0, candidates, weights, threshold)
    if tried is None:
        tried = try_policies(model, path, q0, policies or policy_grid(candidates, weights),
                             threshold)
    baseline = zero.objective(objective, zero)
    tried = sorted(tried, key=lambda figures: figures.objective(objective, zero))
    reasons = []
    for figures in tried:
        if not figures.objective(objective, zero) < (1.0 - MIN_GAIN) * baseline:
            reasons.append(f'no policy beats c = 0 on the {objective} jump')
            break
        checked = evaluate_run(model, path, q0, figures.run, candidates, weights, threshold,
                               name=figures.name, uncompensated=zero.sweeps, w=figures.w,
                               policy=figures.policy, zero_check=zero.check)
        if checked.feasible:
            return replace(checked, planning_time_s=time.perf_counter() - started)
        reasons.append(f'{figures.name}: {checked.reason}')
    return replace(zero, planning_time_s=time.perf_counter() - started,
                   fallback='; '.join(reasons[:3]) or 'no policy to try', zero_check=zero.check)
