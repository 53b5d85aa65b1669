"""Section 3.3: sampling (bisection against exhaustive), constrained fit, segment points."""

from fault_tolerant_planner.core.fitting import (
    CoefficientFunction, fit_boundary_polynomial, fit_coefficient_function)
from fault_tolerant_planner.core.sampling import (
    sample_lock_steps, sample_optimal_c, SampleSet)
import numpy as np
from numpy.polynomial import Polynomial
import pytest


@pytest.fixture(scope='module')
def coarse(scenario_43):
    sc = scenario_43
    path = sc.path()
    steps = sample_lock_steps(path.n_steps, 8)
    grid = np.linspace(-1.6e-3, 1.6e-3, 41)
    args = (sc.arm, path, sc.start_configuration, (1,), steps, grid, sc.position_threshold)
    return sample_optimal_c(*args), sample_optimal_c(*args, exhaustive=True)


def test_bisection_agrees_with_exhaustive_check(coarse):
    fast, full = coarse
    np.testing.assert_array_equal(fast.c, full.c)
    np.testing.assert_array_equal(fast.feasible_interval, full.feasible_interval)
    np.testing.assert_array_equal(fast.has_feasible, full.has_feasible)


def test_sample_optimum_is_the_feasible_minimum(coarse):
    _, full = coarse
    for j in range(len(full.times)):
        feasible = full.grid_feasible[:, j]
        assert full.jump_norm[j] == full.grid_jump_norm[feasible, j].min()
        assert full.jump_norm[j] <= full.jump_norm_uncompensated[j]
        lo, hi = full.feasible_interval[j]
        assert lo <= full.c[j] <= hi


def test_sample_lock_steps():
    steps = sample_lock_steps(240, 40)
    assert len(steps) == 40 and steps[0] == 1 and steps[-1] == 239
    with pytest.raises(ValueError):
        sample_lock_steps(240, 240)


def test_boundary_fit_meets_eq_32_and_recovers_a_polynomial():
    t = np.linspace(0.2, 11.8, 30)
    truth = Polynomial.fromroots([0.0, 12.0, 4.0]) * 1e-5    # order 3, zero at 0 and 12
    coefficients = fit_boundary_polynomial(t, truth(t), 3, 0.0, 12.0)
    np.testing.assert_allclose(coefficients, truth.coef, rtol=1e-9, atol=1e-18)
    noisy = truth(t) + np.random.default_rng(0).normal(scale=1e-6, size=t.size)
    fitted = Polynomial(fit_boundary_polynomial(t, noisy, 5, 0.0, 12.0))
    assert abs(fitted(0.0)) < 1e-15 and abs(fitted(12.0)) < 1e-15


def test_boundary_fit_is_the_constrained_least_squares_solution():
    # KKT system of min ||V a - c||^2 s.t. a(t0) = a(te) = 0, solved independently.
    rng = np.random.default_rng(5)
    t, c = np.sort(rng.uniform(0, 12, 25)), rng.normal(size=25)
    order = 5
    v = np.vander(t, order + 1, increasing=True)
    constraints = np.vander(np.array([0.0, 12.0]), order + 1, increasing=True)
    kkt = np.block([[2 * v.T @ v, constraints.T], [constraints, np.zeros((2, 2))]])
    rhs = np.concatenate([2 * v.T @ c, np.zeros(2)])
    expected = np.linalg.solve(kkt, rhs)[:order + 1]
    np.testing.assert_allclose(fit_boundary_polynomial(t, c, order, 0.0, 12.0), expected,
                               rtol=1e-7, atol=1e-9)
    with pytest.raises(ValueError):
        fit_boundary_polynomial(t, c, 1, 0.0, 12.0)


def _samples(times, c, jump0, interval):
    grid = np.linspace(-1e-3, 1e-3, 201)
    # A jump that is smallest at the sampled optimum and equals jump0 at c = 0.
    jumps = np.abs(grid[:, None] - c[None]) * 10 + (jump0 - np.abs(c) * 10)[None]
    return SampleSet(times=times, lock_steps=np.arange(len(times)), c=c,
                     jump_norm=jump0 - np.abs(c) * 10, jump_norm_uncompensated=jump0,
                     feasible_interval=interval, has_feasible=np.ones(len(times), bool),
                     grid=grid, grid_jump_norm=jumps)


def test_fit_criterion_and_segment_points():
    times = np.linspace(0.5, 11.5, 12)
    c = -4e-4 * np.sin(np.pi * times / 12)
    interval = np.tile([-1e-3, 1e-3], (12, 1))
    interval[-2:] = [-1e-3, -9e-4]          # the fit leaves the feasible region at the end
    samples = _samples(times, c, np.full(12, 0.02), interval)
    fit = fit_coefficient_function(samples, t0=0.0, te=12.0, order=5, threshold=1e-2)
    residual = c - fit.function.polynomial(times)
    assert fit.e == pytest.approx(np.sum(residual**2))
    assert fit.relative_e == pytest.approx(fit.e / np.sum(c**2)) and fit.meets_threshold
    assert fit.beneficial[:-2].all() and not fit.beneficial[-2:].any()
    t_s1, t_s2 = fit.function.segments
    assert t_s1 == 0.0 and times[-3] < t_s2 < times[-2]
    assert fit.function(t_s2 + 0.01) == 0.0
    assert fit.function(5.0) == pytest.approx(fit.function.polynomial(5.0))


def test_order_is_raised_until_the_threshold_is_met():
    times = np.linspace(0.3, 11.7, 40)
    c = -5e-4 * np.clip(times / 2, 0, 1) * np.clip((12 - times) / 2, 0, 1)   # kinked
    samples = _samples(times, c, np.full(40, 0.02), np.tile([-1e-3, 1e-3], (40, 1)))
    low = fit_coefficient_function(samples, t0=0.0, te=12.0, order=3, threshold=1.0,
                                   max_order=3)
    raised = fit_coefficient_function(samples, t0=0.0, te=12.0, order=3, threshold=1e-3,
                                      max_order=12)
    assert raised.order > 3 and raised.e < low.e


def test_coefficient_function_cut():
    function = CoefficientFunction(coefficients=np.array([1.0, 2.0]), segments=(1.0, 2.0))
    np.testing.assert_array_equal(function(np.array([0.5, 1.0, 1.5, 2.0, 2.5])),
                                  [0.0, 3.0, 4.0, 5.0, 0.0])
