"""
The direct c(t) of eq. (30) in tens of milliseconds: Gauss-Newton on the jumps alone.

The objective is that of :func:`direct_fit.fit_direct` (``Objective.MEAN``): c(t) =
tau (1 - tau) sum_j b_j B_j,p(tau) (eq. 32 built in), and the weighted mean over the lock
steps f = 1..N (and the joints k considered) of the jump norm

    || r_kf(b) ||,   r_kf = task_k(q_f) + c(t_f) null_k(q_f) - qd_f     (eq. 14),

q_f and qd_f those of the lock-free run with c(t). A jump needs only the first reduced
command at q_f, so no locked run is simulated while fitting: each evaluation is one batch
of P + 1 lock-free runs (b, and b + h e_j for each of the P weights: the forward differences
of r, which also carry how the configurations move with c) and the lock commands at every f.
Each step minimises the convex model sum_kf w_k || r_kf + R_kf delta || / N by Newton's
method (exact Hessian of the smoothed norm, backtracking); the step is kept if the exact
objective drops, else halved (at most ``HALVINGS`` times).

Where :func:`direct_fit.fit_direct` holds the configurations fixed within a step (a fixed
point of the surrogate), this takes their change with b into account, so it converges to a
stationary point of the exact objective itself (on the 4.3 path 1.6707e-3 rad/s against the
fixed point's 1.6761e-3, in 5 steps). Stopping rule: the model predicts a relative gain
below ``SETTLED`` (1e-6) from the current b; ``MAX_STEPS`` (30) without that is not converged.
"""

from dataclasses import dataclass

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.direct_fit import bernstein_basis, BernsteinCoefficient
from fault_tolerant_planner.core.path import TaskPath
from fault_tolerant_planner.core.sweep import free_run, FreeRun, lock_commands_of_run
import numpy as np

SMOOTHING = 1e-9      # rad/s, as in direct_fit: ||r|| -> sqrt(||r||^2 + SMOOTHING^2)
SETTLED = 1e-6        # stop when the model predicts less than this relative gain
MAX_STEPS = 30
HALVINGS = 12
DIFFERENCE = 1e-5     # forward-difference step of b, relative to its natural scale


@dataclass(frozen=True)
class FastFit:
    """
    A c(t) of eq. (30) fitted on the jumps alone.

    :ivar function: c(t) in the Bernstein form of :mod:`direct_fit`.
    :ivar objective: weighted mean jump with c(t), rad/s (from the exact lock commands).
    :ivar objective_zero: the same with c = 0, rad/s.
    :ivar mean_jump: mean jump per joint considered with c(t), shape (K,), rad/s.
    :ivar mean_jump_zero: the same with c = 0, shape (K,), rad/s.
    :ivar joint_weights: weight per joint, shape (K,) (default 1 / mean jump with c = 0).
    :ivar run: the lock-free run with c(t).  :ivar zero_run: the one with c = 0.
    :ivar steps: Gauss-Newton steps taken.  :ivar evaluations: batches of runs made.
    :ivar converged: the stopping rule was met.  :ivar reason: why not, if not.
    """

    function: BernsteinCoefficient
    objective: float
    objective_zero: float
    mean_jump: np.ndarray
    mean_jump_zero: np.ndarray
    joint_weights: np.ndarray
    run: FreeRun
    zero_run: FreeRun
    steps: int
    evaluations: int
    converged: bool
    reason: str = ''


def _jump_residuals(model: ArmModel, path: TaskPath, run: FreeRun, joints: list[int]
                    ) -> np.ndarray:
    """Return the jump of a lock of each joint at every f = 1..N of every run, (B, K, N, n)."""
    out = np.empty((run.q.shape[0], len(joints), path.n_steps, model.n_joints))
    for j, k in enumerate(joints):
        command = lock_commands_of_run(model, path, run, (k,))
        out[:, j] = command - run.qd[:, 1:]
    return out


def _solve_model(r0: np.ndarray, jac: np.ndarray, weights: np.ndarray
                 ) -> tuple[np.ndarray, float]:
    """
    Minimise sum_i weights_i sqrt(||r0_i + jac_i x||^2 + SMOOTHING^2) over x; convex.

    :param r0: shape (M, n).  :param jac: shape (M, n, P).  :param weights: shape (M,).
    :return: the minimiser x (P,) and the model's value there.
    """
    x = np.zeros(jac.shape[-1])
    gram = np.einsum('mip,miq->mpq', jac, jac)

    def value(point: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        residual = r0 + jac @ point
        norm = np.sqrt(np.einsum('mi,mi->m', residual, residual) + SMOOTHING**2)
        return float(weights @ norm), residual, norm

    current, residual, norm = value(x)
    for _ in range(50):
        projected = np.einsum('mip,mi->mp', jac, residual)
        share = weights / norm
        gradient = share @ projected
        hessian = (np.einsum('m,mpq->pq', share, gram)
                   - np.einsum('m,mp,mq->pq', share / norm**2, projected, projected))
        ridge = 1e-12 * np.trace(hessian) + 1e-300
        step = -np.linalg.solve(hessian + ridge * np.eye(len(x)), gradient)
        slope = float(gradient @ step)
        if not slope < -1e-15 * current:
            break
        t = 1.0
        while True:
            trial, trial_residual, trial_norm = value(x + t * step)
            if trial <= current + 1e-4 * t * slope or t < 1e-10:
                break
            t *= 0.5
        x, current, residual, norm = x + t * step, trial, trial_residual, trial_norm
    return x, current


def fit_fast(model: ArmModel, path: TaskPath, q0: np.ndarray, joints: list[int], *,
             joint_weights: np.ndarray | None = None, degree: int = 6,
             max_steps: int = MAX_STEPS) -> FastFit:
    """
    Fit c(t) for the weighted mean jump over every lock step of ``joints`` (eq. 30).

    :param model: the arm (every joint healthy before the lock: plan a locked arm on its
        :func:`reduced_arm.reduced_arm`).
    :param path: the task.  :param q0: start configuration, shape (n,), rad.
    :param joints: indices of the joints whose lock is considered.
    :param joint_weights: weight per joint, shape (K,) (default: 1 / mean jump with c = 0,
        the mean *relative* jump, as :func:`direct_fit.fit_direct`).
    :param degree: Bernstein degree p.
    :param max_steps: Gauss-Newton steps at most.
    """
    basis = bernstein_basis(path.times, path.duration, degree)
    size = degree + 1
    count = path.n_steps

    def evaluate(b: np.ndarray, h: float) -> tuple[FreeRun, np.ndarray]:
        weights_b = np.vstack([b, b + h * np.eye(size)])
        run = free_run(model, path, q0, weights_b @ basis.T)
        return run, _jump_residuals(model, path, run, joints)

    zero = np.zeros(size)
    # The natural scale of b: the c that cancels the mean c = 0 jump with the mean null term.
    zero_run = free_run(model, path, q0, np.vstack([np.zeros(count + 1), np.ones(count + 1)]))
    residual = _jump_residuals(model, path, zero_run, joints)
    null_size = np.linalg.norm(residual[1] - residual[0], axis=-1).mean()
    jump_zero = np.linalg.norm(residual[0], axis=-1).mean(axis=-1)            # (K,)
    scale = float(jump_zero.mean() / max(null_size, 1e-300) / basis.max())
    if not (np.isfinite(scale) and scale > 0):
        scale = 1.0                 # no jump or no null term to scale b by
    if joint_weights is None:
        joint_weights = 1.0 / np.maximum(jump_zero, 1e-12)
    joint_weights = np.asarray(joint_weights, dtype=float)
    share = np.repeat(joint_weights / (joint_weights.sum() * count), count)   # (K N,)

    def exact(res: np.ndarray) -> float:
        return float(share @ np.linalg.norm(res, axis=-1).ravel())

    h = DIFFERENCE * scale
    b, evaluations = zero, 1
    run, res = evaluate(b, h)
    value = exact(res[0])
    objective_zero = value
    converged, reason, taken = False, '', 0
    for taken in range(max_steps + 1):
        if not np.isfinite(value):
            reason = 'a jump is not finite (a singular reduced Jacobian at some lock step)'
            break
        if value == 0.0:
            converged = True
            break
        r0 = res[0].reshape(-1, model.n_joints)
        jac = ((res[1:] - res[0]) / h).reshape(size, -1, model.n_joints).transpose(1, 2, 0)
        x, predicted = _solve_model(r0, jac * scale, share)
        if value - predicted <= SETTLED * value:
            converged = True
            break
        if taken == max_steps:
            reason = (f'c(t) did not settle in {max_steps} Gauss-Newton steps (the model still '
                      f'predicts {1 - predicted / value:.2g} relative gain)')
            break
        step = x * scale
        for _ in range(HALVINGS):
            trial_run, trial_res = evaluate(b + step, h)
            evaluations += 1
            trial = exact(trial_res[0])
            if trial < value:
                break
            step = 0.5 * step
        else:
            reason = f'no Gauss-Newton step lowers the mean jump at step {taken + 1}'
            break
        b, run, res, value = b + step, trial_run, trial_res, trial
    mean_jump = np.linalg.norm(res[0], axis=-1).mean(axis=-1)
    return FastFit(function=BernsteinCoefficient(weights=b, duration=path.duration),
                   objective=value, objective_zero=objective_zero, mean_jump=mean_jump,
                   mean_jump_zero=jump_zero, joint_weights=joint_weights, run=run.row(0),
                   zero_run=zero_run.row(0), steps=taken, evaluations=evaluations,
                   converged=converged, reason=reason)
