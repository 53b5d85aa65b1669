"""
c(t) optimised directly for eq. (30): the mean jump over every lock time at once.

The paper samples optimal constants and fits a polynomial (:mod:`fitting`); that function is
not what minimises the jump of an unexpected lock. Here c(t) is parametrised smoothly with
eq. (32) built in,

    c(t) = tau (1 - tau) sum_j b_j B_j,p(tau),     tau = t / T,

B_j,p the Bernstein basis of degree p (well conditioned on [0, 1]), so there is no cut at
segment points and no new jump in a lock-free run. The objective is the mean over lock steps
f = 1..N (and over joints k with weights, for a lock of an unknown joint) of

    || ~qd_{f+1} - qd_f ||
        = || task_k(q_f) + c_f null_k(q_f) - task(q_{f-1}) - c_{f-1} null(q_{f-1}) ||

With the configurations held at those of the current c(t), each jump is affine in b and the
mean of norms is convex; it is minimised (BFGS, analytic gradient), the run is redone with the
new c(t), and this is repeated until b settles (a Gauss-Newton-like fixed point, since c moves
the configurations only slightly).

Stopping rule: the outer iteration stops when ||b_new - b|| <= 1e-3 ||b_new|| (b settled to
0.1 %; the exact objective has then settled to about 1e-7 relative on 4.3, 9 iterations);
after ``max_iterations`` (30) without that the result says it did not converge. Each inner
BFGS solve must converge: scipy's success, or its "precision loss" stop with a gradient
norm <= 1e-6 of the objective value (b in units of 1e-3), i.e. flat to rounding; else the
result says which iteration failed and why. The best exact iterate is kept (the fixed point
can overshoot).

The result is then checked at every step with the exact sweeps
(:func:`verification.check_coefficient`: eq. 12 for the lock-free run and every locked run,
the position threshold of eq. 26). If it fails and c = 0 passes, b is shrunk towards 0 by
bisection on the factor (8 halvings, the largest passing factor kept); if c = 0 fails as
well, no shrink can be trusted to help and the result is a failure naming the breach.

For a lock of an unknown joint the default weight of joint k is 1 / (its mean jump with
c = 0), so the objective is the mean *relative* jump: otherwise the locks with large jumps that
compensation cannot reduce decide c(t) alone. ``Objective.MAX`` minimises the worst weighted
jump instead (the max over t of eq. 27/30 itself), through the smooth maximum
(1/beta) log sum exp(beta m), which is convex in b like the mean; beta is set so that the
smoothing is about 1 % of the initial worst jump.
"""

from dataclasses import dataclass

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.joint_lock import healthy_mask
from fault_tolerant_planner.core.methods import Objective
from fault_tolerant_planner.core.path import TaskPath
from fault_tolerant_planner.core.resolved_rate import rate_terms
from fault_tolerant_planner.core.simulation import function_table, healthy_runs
from fault_tolerant_planner.core.sweep import lock_sweep
from fault_tolerant_planner.core.verification import check_coefficient, CoefficientCheck
import numpy as np
from scipy.optimize import minimize
from scipy.special import comb

SMOOTHING = 1e-9   # rad/s: ||r|| is replaced by sqrt(||r||^2 + SMOOTHING^2) in the solver
SETTLED = 1e-3     # outer stopping rule: ||b_new - b|| <= SETTLED ||b_new||
MAX_ITERATIONS = 30
FLAT_GRADIENT = 1e-6   # BFGS "precision loss" accepted when ||grad|| <= this * objective
SHRINK_HALVINGS = 8
CONTRACTING = 0.05   # relative change of b below which the iteration is taken as contracting


def bernstein_basis(times: np.ndarray, duration: float, degree: int) -> np.ndarray:
    """Basis tau (1 - tau) B_j,p(tau) at the given times, shape (len(times), degree + 1)."""
    tau = np.clip(np.asarray(times, dtype=float) / duration, 0.0, 1.0)
    j = np.arange(degree + 1)
    bernstein = comb(degree, j) * tau[:, None] ** j * (1.0 - tau[:, None]) ** (degree - j)
    return (tau * (1.0 - tau))[:, None] * bernstein


@dataclass(frozen=True)
class BernsteinCoefficient:
    """
    c(t) = tau (1 - tau) sum_j b_j B_j,p(tau), tau = t / T; zero outside [0, T].

    :ivar weights: b_j, shape (p + 1,), rad^2/(m^3 s).  :ivar duration: T, s.
    """

    weights: np.ndarray
    duration: float

    @property
    def degree(self) -> int:
        """Return the Bernstein degree p."""
        return len(self.weights) - 1

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        """c(t), same shape as t, rad^2/(m^3 s)."""
        t = np.asarray(t, dtype=float)
        return (bernstein_basis(np.atleast_1d(t), self.duration, self.degree)
                @ self.weights).reshape(t.shape)


@dataclass(frozen=True)
class DirectFit:
    """
    A directly optimised c(t).

    :ivar function: the coefficient function.
    :ivar iterations: outer iterations used.
    :ivar shrink: factor applied to b to pass the checks (1: none).
    :ivar sweeps: exact sweep per joint considered, {joint index: SweepResult}.
    :ivar uncompensated: the same with c = 0.
    :ivar objective: what was minimised (:class:`methods.Objective`).
    :ivar success: the iteration converged and c(t) passes the checks (when a threshold was
        given).  :ivar reason: why not, in one line, if not.
    :ivar converged: the outer iteration settled and every inner solve converged.
    :ivar check: the checks of the returned c(t) (None without a threshold).
    :ivar joint_weights: the weight of each joint considered, shape (K,), in ``sweeps`` order.
    """

    function: BernsteinCoefficient
    iterations: int
    shrink: float
    sweeps: dict
    uncompensated: dict
    objective: Objective = Objective.MEAN
    success: bool = True
    reason: str = ''
    converged: bool = True
    check: CoefficientCheck | None = None
    joint_weights: np.ndarray | None = None


def _jump_model(model: ArmModel, path: TaskPath, q0: np.ndarray, c_table: np.ndarray,
                joints: list[int], basis: np.ndarray):
    """Affine model of every jump in b: residual = constant + matrix @ b, per (joint, f)."""
    run = healthy_runs(model, path, q0, function_table(c_table, path))
    q = run.q[0]
    steps = np.arange(1, path.n_steps + 1)
    healthy = rate_terms(model, q[steps - 1], path.velocity[steps - 1], healthy_mask(
        model.n_joints))
    constants, matrices = [], []
    for k in joints:
        reduced = rate_terms(model, q[steps], path.velocity[steps],
                             healthy_mask(model.n_joints, [k]))
        # The hold after the task (step N) is zero whatever c: drop its c term.
        hold = (steps == path.n_steps)[:, None]
        task_reduced = np.where(hold, 0.0, reduced.task)
        null_reduced = np.where(hold, 0.0, reduced.null)
        constants.append(task_reduced - healthy.task)                      # (N, n)
        matrices.append(null_reduced[:, :, None] * basis[steps][:, None, :]
                        - healthy.null[:, :, None] * basis[steps - 1][:, None, :])
    return np.stack(constants), np.stack(matrices)                       # (K, N, n[, P])


def _solve_surrogate(constants: np.ndarray, matrices: np.ndarray, joint_weights: np.ndarray,
                     start: np.ndarray, worst: bool = False) -> tuple[np.ndarray, str]:
    """
    Minimise the weighted mean (or smooth max) of ||constant + matrix @ b||; convex.

    :return: the minimiser b, and ``''`` if BFGS converged (see the module's stopping rule),
        else its message.
    """
    scale = 1e-3     # b is of order 1e-4: optimise x = b / scale, of order 0.1
    if worst:
        weights = np.broadcast_to(joint_weights[:, None], constants.shape[:2])
        initial = weights * np.linalg.norm(constants + matrices @ start, axis=-1)
        beta = np.log(initial.size) / (0.01 * initial.max())
    else:
        weights = joint_weights[:, None] / (joint_weights.sum() * constants.shape[1])

    def objective(x: np.ndarray) -> tuple[float, np.ndarray]:
        residual = constants + matrices @ (x * scale)
        norm = np.sqrt(np.sum(residual**2, axis=-1) + SMOOTHING**2)
        if worst:
            value = weights * norm
            share = np.exp(beta * (value - value.max()))
            total = share.sum()
            factor = weights * share / total / norm
            return (float(value.max() + np.log(total) / beta),
                    np.einsum('kf,kfi,kfip->p', factor, residual, matrices) * scale)
        gradient = np.einsum('kf,kfi,kfip->p', weights / norm, residual, matrices) * scale
        return float(np.sum(weights * norm)), gradient

    result = minimize(objective, start / scale, jac=True, method='BFGS',
                      options={'gtol': 1e-12, 'maxiter': 500})
    flat = (result.status == 2 and np.all(np.isfinite(result.jac))
            and np.linalg.norm(result.jac) <= FLAT_GRADIENT * abs(result.fun))
    return result.x * scale, '' if result.success or flat else str(result.message)


def fit_direct(model: ArmModel, path: TaskPath, q0: np.ndarray, joints: list[int], *,
               joint_weights: np.ndarray | None = None, degree: int = 6,
               threshold: np.ndarray | None = None, iterations: int | None = None,
               objective: Objective = Objective.MEAN, uncompensated: dict | None = None
               ) -> DirectFit:
    """
    Optimise c(t) for the mean (or worst) jump over every lock step of ``joints``.

    :param joints: indices of the joints whose lock is considered.
    :param joint_weights: weight per joint (default: 1 / mean jump with c = 0).
    :param objective: mean or max of the weighted jumps (``'mean'`` and ``'max'`` also do).
    :param iterations: outer iterations at most (default :data:`MAX_ITERATIONS`); the
        result is not ``converged`` if b has not settled by then.
    :param degree: Bernstein degree p.
    :param threshold: l of eq. (26), shape (3,), m; None: no checks (and no shrink).
    :param uncompensated: {joint: SweepResult with c = 0} if already at hand.
    """
    if objective not in tuple(Objective):
        raise ValueError(f"objective must be 'mean' or 'max', got {objective!r}")
    objective = Objective(objective)
    worst = objective == Objective.MAX
    iterations = MAX_ITERATIONS if iterations is None else iterations
    zero = np.zeros(path.n_steps + 1)
    known = uncompensated or {}
    uncompensated = {k: known[k] if k in known else lock_sweep(model, path, q0, zero, (k,))
                     for k in joints}
    if joint_weights is None:
        joint_weights = np.array([1.0 / max(uncompensated[k].average_jump, 1e-12)
                                  for k in joints])
    joint_weights = np.asarray(joint_weights, dtype=float)
    basis = bernstein_basis(path.times, path.duration, degree)

    def sweep_all(b: np.ndarray) -> dict:
        return {k: lock_sweep(model, path, q0, basis @ b, (k,)) for k in joints}

    def exact(sweeps: dict) -> float:
        if worst:
            return max(w * float(sweeps[k].jump_norm.max())
                       for w, k in zip(joint_weights, joints))
        value = sum(w * sweeps[k].average_jump for w, k in zip(joint_weights, joints))
        return value / joint_weights.sum()

    b = np.zeros(degree + 1)
    best, best_sweeps = b, uncompensated
    best_value = exact(uncompensated)
    used, settled, failure, change = 0, False, '', np.inf
    for used in range(1, iterations + 1):
        constants, matrices = _jump_model(model, path, q0, basis @ b, joints, basis)
        new, message = _solve_surrogate(constants, matrices, joint_weights, b, worst)
        if message:
            failure = f'BFGS did not converge in outer iteration {used}: {message}'
            break
        change = np.linalg.norm(new - b) / max(np.linalg.norm(new), 1e-300)
        b = new
        settled = change <= SETTLED
        if settled or change > CONTRACTING or used == iterations:
            # The fixed point can overshoot while b still moves a lot: keep the best exact
            # run. Once it contracts, only its end point needs the exact sweeps.
            sweeps = sweep_all(new)
            value = exact(sweeps)
            if value < best_value:
                best, best_value, best_sweeps = new, value, sweeps
        if settled:
            break
    if not settled and not failure:
        failure = (f'b did not settle in {iterations} outer iterations (last relative change '
                   f'{change:.2g} > {SETTLED:g})')
    b, sweeps = best, best_sweeps
    shrink, check = 1.0, None
    if threshold is not None:
        def check_of(candidate: dict) -> CoefficientCheck:
            return check_coefficient(model, path, q0, candidate, threshold,
                                     uncompensated=uncompensated)

        check = check_of(sweeps)
        if not check.ok:
            zero_check = check_of(uncompensated)
            if zero_check.ok:
                shrink, sweeps, check = _shrink(b, sweep_all, check_of)
                if not check.ok:
                    failure = _join(f'no shrink of c(t) passes the checks: {check.reason}',
                                    failure)
            else:
                failure = _join(f'{check.reason}; c = 0 fails as well: {zero_check.reason}',
                                failure)
    return DirectFit(function=BernsteinCoefficient(weights=shrink * b, duration=path.duration),
                     iterations=used, shrink=shrink, sweeps=sweeps,
                     uncompensated=uncompensated, objective=objective,
                     success=not failure, reason=failure,
                     converged=settled, check=check, joint_weights=joint_weights)


def _join(first: str, then: str) -> str:
    """Return both reasons on one line, the first first (either may be empty)."""
    return '; '.join(reason for reason in (first, then) if reason)


def _shrink(b: np.ndarray, sweep_all, check_of) -> tuple[float, dict, CoefficientCheck]:
    """
    Return the largest factor s in (0, 1) found by bisection with s b passing the checks.

    c = 0 (s = 0) passes; ``SHRINK_HALVINGS`` halvings of [0, 1] are tried.

    :param sweep_all: b -> {joint: SweepResult}.  :param check_of: sweeps -> checks.
    :return: the factor, its sweeps and its checks; if none passes, the smallest factor
        tried with its (failed) checks.
    """
    good, bad = 0.0, 1.0
    good_sweeps = good_check = last_failure = None
    for _ in range(SHRINK_HALVINGS):
        mid = 0.5 * (good + bad)
        sweeps = sweep_all(mid * b)
        check = check_of(sweeps)
        if check.ok:
            good, good_sweeps, good_check = mid, sweeps, check
        else:
            bad, last_failure = mid, check
    if good_check is None:
        return bad, sweeps, last_failure
    return good, good_sweeps, good_check
