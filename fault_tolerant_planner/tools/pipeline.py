"""The paper's offline pipeline on a scenario: known-t_f search, sampling, fit and sweep."""

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fault_tolerant_planner.core.direct_fit import DirectFit, fit_direct
from fault_tolerant_planner.core.fitting import Fit, fit_coefficient_function
from fault_tolerant_planner.core.optimizer import ConstantCResult, optimize_constant_c
from fault_tolerant_planner.core.sampling import sample_lock_steps, sample_optimal_c, SampleSet
from fault_tolerant_planner.core.scenario import Scenario
from fault_tolerant_planner.core.sweep import lock_sweep, SweepResult
from fault_tolerant_planner.core.trajectory import simulate, Trajectory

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


def unknown_lock(scenario: Scenario, *, progress: Progress = _silent) -> UnknownLock:
    """Sample the optimal c at m lock times, fit c_k(t), and verify it at every step."""
    path = scenario.path()
    locked = (scenario.lock_index,)
    q0 = scenario.start_configuration
    progress('sampling optimal c', 0.0)
    steps = sample_lock_steps(path.n_steps, scenario.sampling.failure_times)
    samples = sample_optimal_c(scenario.arm, path, q0, locked, steps,
                               scenario.c_search.grid(), scenario.position_threshold)
    progress('fitting c_k(t)', 0.6)
    fit = fit_coefficient_function(samples, t0=0.0, te=path.duration,
                                   order=scenario.sampling.polynomial_order,
                                   threshold=scenario.sampling.fit_threshold)
    progress('verification sweep', 0.7)
    before = lock_sweep(scenario.arm, path, q0, np.zeros(path.n_steps + 1), locked)
    after = lock_sweep(scenario.arm, path, q0, fit.function(path.times), locked)
    progress('done', 1.0)
    return UnknownLock(samples=samples, fit=fit, sweep_before=before, sweep_after=after)


def recoverable_joints(scenario: Scenario) -> tuple[list[int], list[int]]:
    """Joints whose uncompensated lock keeps the task within the threshold, and the others.

    A lock that already drives the end-effector beyond l with c = 0 (an elbow joint of this
    arm) is one no choice of c(t) rescues; an unknown-joint c(t) leaves it out.
    """
    path = scenario.path()
    zero = np.zeros(path.n_steps + 1)
    good, bad = [], []
    for k in range(scenario.arm.n_joints):
        sweep = lock_sweep(scenario.arm, path, scenario.start_configuration, zero, (k,))
        (good if np.all(sweep.max_deviation <= scenario.position_threshold) else bad).append(k)
    return good, bad


def direct_lock(scenario: Scenario, joints: list[int], *, weights: np.ndarray | None = None,
                degree: int = 6, objective: str = 'mean') -> DirectFit:
    """c(t) optimised directly for the mean (or worst) jump over every lock time."""
    return fit_direct(scenario.arm, scenario.path(), scenario.start_configuration, joints,
                      joint_weights=weights, degree=degree,
                      threshold=scenario.position_threshold, objective=objective)
