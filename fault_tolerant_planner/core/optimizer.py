"""
Optimal constant c for a lock at a known time (Section 3.2, steps a-e).

The search is over a signed grid of c (rad^2/(m^3 s)); nothing in the method requires c >= 0,
and the paper's numeric values of c are not in the units of its own eq. (18), so they do not
carry over. Steps:

a. feasible region: every grid value whose run meets eq. (12) and (26) (see :mod:`feasibility`);
   the reported interval is the contiguous feasible run of grid values around the optimum;
b-e. the objective f(c) = ||~qd_{f+1} - qd_f|| (eq. 14/20) on every grid value, the feasible
   minimum taken;
then a bounded scalar minimisation (Brent, :func:`scipy.optimize.minimize_scalar`) between the
optimum's grid neighbours, kept only if its run is feasible and its jump smaller.
"""

from dataclasses import dataclass

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.feasibility import (
    check_after_lock, lock_candidates, prelock_runs)
from fault_tolerant_planner.core.joint_lock import healthy_mask
from fault_tolerant_planner.core.path import TaskPath
import numpy as np
from scipy.optimize import minimize_scalar


@dataclass(frozen=True)
class ConstantCResult:
    """
    Outcome of the search for one lock step.

    :ivar c: optimal c, rad^2/(m^3 s) (0 when nothing is feasible, see ``success``).
    :ivar jump: velocity jump at the lock with that c, shape (n,), rad/s.
    :ivar jump_norm: its norm, rad/s.
    :ivar jump_uncompensated: the jump with c = 0, shape (n,), rad/s.
    :ivar feasible_interval: (c_min, c_max) of the feasible grid run around the optimum.
    :ivar max_deviation: max |p_e - x_d| per axis with the optimal c, shape (3,), m.
    :ivar grid: the c grid, shape (G,).  :ivar grid_jump_norm: f(c), shape (G,).
    :ivar grid_feasible: shape (G,).
    :ivar refined: the optimum comes from the refinement, not the grid.
    :ivar success: a feasible c was found.  :ivar reason: why not, if not.
    """

    c: float
    jump: np.ndarray
    jump_norm: float
    jump_uncompensated: np.ndarray
    feasible_interval: tuple[float, float]
    max_deviation: np.ndarray
    grid: np.ndarray
    grid_jump_norm: np.ndarray
    grid_feasible: np.ndarray
    refined: bool
    success: bool
    reason: str = ''

    @property
    def reduction(self) -> float:
        """1 - ||jump|| / ||jump at c = 0||, as a fraction."""
        return 1.0 - self.jump_norm / float(np.linalg.norm(self.jump_uncompensated))


def contiguous_run(mask: np.ndarray, index: int) -> tuple[int, int]:
    """First and last index of the run of True values in ``mask`` (1-D) containing ``index``."""
    lo = index
    while lo > 0 and mask[lo - 1]:
        lo -= 1
    hi = index
    while hi < len(mask) - 1 and mask[hi + 1]:
        hi += 1
    return lo, hi


def evaluate_grid(model: ArmModel, path: TaskPath, q0: np.ndarray, locked: tuple[int, ...],
                  lock_step: int, c_grid: np.ndarray, threshold: np.ndarray):
    """Jump and full feasibility of every grid value for one lock step (two batched runs)."""
    healthy = healthy_mask(model.n_joints, locked)
    prelock = prelock_runs(model, path, q0, c_grid)
    candidates = lock_candidates(model, path, prelock, healthy, np.array([lock_step]),
                                 threshold)
    index = np.arange(len(c_grid))
    after = check_after_lock(model, path, prelock, candidates, healthy, threshold, index,
                             np.zeros_like(index))
    return candidates, after


def optimize_constant_c(model: ArmModel, path: TaskPath, q0: np.ndarray,
                        locked: tuple[int, ...], lock_step: int, c_grid: np.ndarray,
                        threshold: np.ndarray, *, refine: bool = True) -> ConstantCResult:
    """
    Find the c minimising the jump at a lock at step ``lock_step`` (Section 3.2).

    :param q0: start configuration, shape (n,), rad.
    :param locked: indices of the joints that lock.
    :param c_grid: candidate values, shape (G,), rad^2/(m^3 s); should contain 0.
    :param threshold: l of eq. (26), shape (3,), m.
    """
    c_grid = np.asarray(c_grid, dtype=float)
    candidates, after = evaluate_grid(model, path, q0, locked, lock_step, c_grid, threshold)
    jump_norm = candidates.jump_norm[:, 0]
    zero = int(np.argmin(np.abs(c_grid)))
    uncompensated = candidates.jump[zero, 0]
    if c_grid[zero] != 0.0:
        from fault_tolerant_planner.core.trajectory import simulate
        run = simulate(model, path, q0, 0.0, locked=locked, lock_step=lock_step)
        uncompensated = run.jump
    feasible = after.feasible
    if not feasible.any():
        return ConstantCResult(
            c=0.0, jump=uncompensated, jump_norm=float(np.linalg.norm(uncompensated)),
            jump_uncompensated=uncompensated, feasible_interval=(np.nan, np.nan),
            max_deviation=after.max_deviation[zero], grid=c_grid, grid_jump_norm=jump_norm,
            grid_feasible=feasible, refined=False, success=False,
            reason='no grid value of c meets the position threshold and joint limits')
    best = int(np.flatnonzero(feasible)[np.argmin(jump_norm[feasible])])
    lo, hi = contiguous_run(feasible, best)
    c_best, jump_best = float(c_grid[best]), candidates.jump[best, 0]
    deviation, refined = after.max_deviation[best], False
    if refine:
        bounds = (c_grid[max(best - 1, lo)], c_grid[min(best + 1, hi)])
        refined_c = _refine(model, path, q0, locked, lock_step, bounds)
        if refined_c is not None:
            check, check_after = evaluate_grid(model, path, q0, locked, lock_step,
                                               np.array([refined_c]), threshold)
            if check_after.feasible[0] and check.jump_norm[0, 0] < jump_norm[best]:
                c_best, jump_best = refined_c, check.jump[0, 0]
                deviation, refined = check_after.max_deviation[0], True
    return ConstantCResult(
        c=c_best, jump=jump_best, jump_norm=float(np.linalg.norm(jump_best)),
        jump_uncompensated=uncompensated, feasible_interval=(float(c_grid[lo]),
                                                             float(c_grid[hi])),
        max_deviation=deviation, grid=c_grid, grid_jump_norm=jump_norm,
        grid_feasible=feasible, refined=refined, success=True)


def _refine(model: ArmModel, path: TaskPath, q0: np.ndarray, locked: tuple[int, ...],
            lock_step: int, bounds: tuple[float, float]) -> float | None:
    """Bounded Brent minimisation of the jump between two grid values; None if degenerate."""
    if not bounds[1] > bounds[0]:
        return None
    healthy = healthy_mask(model.n_joints, locked)

    def objective(c: float) -> float:
        prelock = prelock_runs(model, path, q0, np.array([c]), last_step=lock_step)
        return float(lock_candidates(model, path, prelock, healthy, np.array([lock_step]),
                                     np.full(3, np.inf)).jump_norm[0, 0])

    result = minimize_scalar(objective, bounds=bounds, method='bounded',
                             options={'xatol': (bounds[1] - bounds[0]) * 1e-4})
    return float(result.x) if result.success else None
