"""
Compensation over the whole null space: each command chosen among every J qd = xd.

The paper's compensation lives on one line of the null space, c (I - J^+ J) grad w. For a lock
of joint k at t_f, the planner's next command is the reduced min-norm solution

    u_k(q) = pad_k((^kJ)^+ xd)          (eq. 13: zero at joint k),

and every u_k solves the full task too (J u_k = ^kJ (^kJ)^+ xd = xd): the commands that make
a lock of a candidate joint change nothing are themselves solutions of the task. A policy
therefore commands, at every step, a point of the convex hull of the candidates' u_k, which
keeps J qd = xd (the hull lies in that affine set) and moves the command towards the
commands a lock would switch to:

    qd* = argmin_x  R_kappa(||x - u_1||, ..., ||x - u_K||),
    qd  = J^+ xd + share (qd* - J^+ xd),                       share in [0, 1],

with R_kappa the risk of the candidates' jumps under their weights w_k (sum 1):
R_0 = sum_k w_k d_k (the expected jump), R_kappa = (1 / beta) log sum_k w_k exp(beta d_k)
with beta = kappa / spread (spread: the largest distance of a u_k from their weighted mean),
which tends to the worst jump max_k d_k as kappa grows. With one candidate qd* = u_k exactly:
the *exclusion* policy (the reduced arm's solution from the start, the joint never moves),
for which a lock of that joint changes no command, bit for bit. ``share`` = 0 is c = 0.

The objective is convex in x; it is minimised by Newton's method (exact Hessian of the
smoothed norms, backtracking), from the weighted mean. The jump at a lock at t_f is
u_k(q_f) - qd_f (eq. 14), qd_f chosen at q_{f-1}; per-step rules do not see what the next
steps cost, so each policy is evaluated over every lock step of the path and kept only where
it beats c = 0 (:mod:`policy_search`).
"""

from dataclasses import dataclass

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.joint_lock import healthy_mask
from fault_tolerant_planner.core.path import TaskPath
from fault_tolerant_planner.core.resolved_rate import rate_terms
from fault_tolerant_planner.core.sweep import FreeRun
import numpy as np

SMOOTHING = 1e-9     # rad/s: d_k = sqrt(||x - u_k||^2 + SMOOTHING^2)
NEWTON_STEPS = 40
SETTLED = 1e-12      # stop when the Newton step is below this share of the spread
CONTINUATION = 30.0  # risks above this start from the optimum at a tenth of the risk


@dataclass(frozen=True)
class NullSpacePolicy:
    """
    A rule that picks each command in the null space for a lock of one of ``candidates``.

    :ivar candidates: indices of the joints whose lock the policy is for, shape (K,).
    :ivar weights: weight of each candidate (how likely its lock is), shape (K,), sum 1.
    :ivar risk: kappa >= 0: 0 minimises the expected jump, large values the worst one.
    :ivar share: share in [0, 1] of the way from J^+ xd (c = 0) to the risk optimum.
    """

    candidates: tuple[int, ...]
    weights: np.ndarray
    risk: float = 0.0
    share: float = 1.0

    def __post_init__(self) -> None:
        """Check the fields; normalise the weights."""
        weights = np.asarray(self.weights, dtype=float)
        if not self.candidates or weights.shape != (len(self.candidates),):
            raise ValueError('a policy needs one weight per candidate joint, and a candidate')
        if not (np.isfinite(weights).all() and (weights >= 0).all() and weights.sum() > 0):
            raise ValueError(f'candidate weights must be >= 0 and not all 0, got {weights}')
        if not (self.risk >= 0 and 0.0 <= self.share <= 1.0):
            raise ValueError(f'risk must be >= 0 and share in [0, 1], got {self.risk}, '
                             f'{self.share}')
        object.__setattr__(self, 'weights', weights / weights.sum())

    @property
    def name(self) -> str:
        """Short words for the policy: ``exclude`` or ``risk 3, share 0.5``."""
        if len(self.candidates) == 1 and self.share == 1.0:
            return 'exclude'
        return f'risk {self.risk:g}, share {self.share:g}'

    def command(self, task: np.ndarray, reduced: np.ndarray) -> np.ndarray:
        """
        Return the command qd for the min-norm solution and the candidates' solutions.

        :param task: J^+ xd, shape (n,), rad/s.
        :param reduced: u_k of each candidate, shape (K, n), rad/s.
        :return: qd, shape (n,), rad/s (nan if any input is).
        """
        best = risk_optimum(reduced, self.weights, self.risk)
        if self.share == 1.0:
            return best
        return task + self.share * (best - task)


def risk_optimum(points: np.ndarray, weights: np.ndarray, risk: float) -> np.ndarray:
    """
    Return argmin_x R_kappa(||x - u_k||) over x, for points u_k (K, n) and weights (K,).

    See the module docstring; one point is returned as it is (the exclusion policy). Above
    :data:`CONTINUATION` the Newton iteration starts from the optimum at a tenth of the risk
    (the objective sharpens towards the max, where a start far off stalls it).
    """
    if len(points) == 1 or not np.isfinite(points).all():
        return points[0].copy() if len(points) == 1 else np.full(points.shape[1], np.nan)
    centre = weights @ points
    spread = float(np.linalg.norm(points - centre, axis=1).max())
    if spread == 0.0:
        return centre
    start = (risk_optimum(points, weights, risk / 10.0) if risk > CONTINUATION
             else centre)
    return _newton(points, weights, risk / spread, start, spread)


def _newton(points: np.ndarray, weights: np.ndarray, beta: float, x: np.ndarray,
            spread: float) -> np.ndarray:
    """Minimise R (beta = kappa / spread) from x by damped Newton steps; see the module."""
    eye = np.eye(points.shape[1])

    def value(point: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        offsets = point - points
        distances = np.sqrt(np.einsum('ki,ki->k', offsets, offsets) + SMOOTHING**2)
        if beta == 0.0:
            return float(weights @ distances), offsets, distances
        top = distances.max()
        return (float(top + np.log(weights @ np.exp(beta * (distances - top))) / beta),
                offsets, distances)

    current, offsets, distances = value(x)
    for _ in range(NEWTON_STEPS):
        if beta == 0.0:
            shares = weights
        else:
            exponent = np.exp(beta * (distances - distances.max())) * weights
            shares = exponent / exponent.sum()
        units = offsets / distances[:, None]
        gradient = shares @ units
        hessian = np.einsum('k,kij->ij', shares / distances,
                            eye - units[:, :, None] * units[:, None, :])
        if beta > 0.0:
            hessian += beta * (np.einsum('k,ki,kj->ij', shares, units, units)
                               - np.outer(gradient, gradient))
        step = -np.linalg.solve(hessian + 1e-12 * np.trace(hessian) * eye, gradient)
        slope = float(gradient @ step)
        if not slope < 0.0 or np.linalg.norm(step) <= SETTLED * spread:
            break
        t = 1.0
        while True:
            trial, trial_offsets, trial_distances = value(x + t * step)
            if trial <= current + 1e-4 * t * slope or t < 1e-8:
                break
            t *= 0.5
        if not trial < current:
            break
        x, current, offsets, distances = x + t * step, trial, trial_offsets, trial_distances
    return x


@dataclass(frozen=True)
class PolicyRun:
    """
    The lock-free run of a policy, as a :class:`sweep.FreeRun` (c = 0 after a lock).

    :ivar run: q, qd, deviation of the run, with c = 0 (the reduced min-norm after a lock).
    :ivar w: manipulability of the full arm at each q_s, shape (N + 1,), m^3.
    """

    run: FreeRun
    w: np.ndarray


def policy_run(model: ArmModel, path: TaskPath, q0: np.ndarray, policy: NullSpacePolicy
               ) -> PolicyRun:
    """
    Run the task lock-free with the policy's commands (eq. 19: q_{s+1} = q_s + qd_{s+1} dt).

    :param q0: start configuration, shape (n,), rad.
    """
    n, steps = model.n_joints, path.n_steps
    masks = [healthy_mask(n, (k,)) for k in policy.candidates]
    full = np.ones(n, dtype=bool)
    q = np.empty((steps + 1, n))
    qd = np.zeros((steps + 1, n))
    position = np.empty((steps + 1, 3))
    w = np.empty(steps + 1)
    q[0] = q0
    for s in range(steps + 1):
        terms = rate_terms(model, q[s], path.velocity[s], full)
        position[s], w[s] = terms.position, terms.w
        if s == steps:
            break
        reduced = np.array([rate_terms(model, q[s], path.velocity[s], mask).task
                            for mask in masks])
        qd[s + 1] = policy.command(terms.task, reduced)
        q[s + 1] = q[s] + qd[s + 1] * path.dt
    run = FreeRun(c=np.zeros((1, steps + 1)), q=q[None], qd=qd[None],
                  deviation=(position - path.position)[None])
    return PolicyRun(run=run, w=w)
