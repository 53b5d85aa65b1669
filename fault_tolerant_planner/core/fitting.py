"""
Coefficient function c_k(t) fitted to the sampled optimal constants (Section 3.3, eq. 31-37).

The polynomial of eq. (31), c(t) = sum_i a_i t^i of order s, is fitted by least squares under
the boundary conditions c(t_0) = c(t_e) = 0 of eq. (32). The constraint is built in: with
tau = (t - t_0) / (t_e - t_0),

    c(t) = tau (1 - tau) r(tau),     r a polynomial of order s - 2,

so an ordinary least-squares fit of r is the constrained fit of c (the paper's own eq. (34)
does not meet eq. (32): it is 6.95 at t = 0). The fit criterion of eq. (33) is the residual sum
of squares e = sum_i (c_i - c(t_i))^2, in (rad^2/(m^3 s))^2. The paper's threshold e_c = 1e-4
is in its own units of c, so the threshold here applies to the relative criterion
e / sum_i c_i^2 (dimensionless); the order is raised until it is met.

Segment points (eq. 35-36): c_k(t) = c(t) on [t_s1, t_s2] and 0 outside, where t_s1 and t_s2
bound the longest run of sample times at which the fitted value is feasible and gives a smaller
jump than c = 0 (eq. 36 is printed with "in epsilon"; it is read as "no better than c = 0").
Samples whose optimum is c = 0 (nothing feasible) are left out of the fit, as in the paper.
"""

from dataclasses import dataclass, field

from fault_tolerant_planner.core.sampling import SampleSet
import numpy as np
from numpy.polynomial import Polynomial


@dataclass(frozen=True)
class CoefficientFunction:
    """
    c_k(t): a polynomial in t between two segment points, zero outside (eq. 37).

    :ivar coefficients: a_0..a_s of eq. (31), ascending powers of t (t in s),
        c in rad^2/(m^3 s).
    :ivar segments: (t_s1, t_s2), s.
    """

    coefficients: np.ndarray
    segments: tuple[float, float]

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        """c_k(t), same shape as t, rad^2/(m^3 s)."""
        t = np.asarray(t, dtype=float)
        inside = (t >= self.segments[0]) & (t <= self.segments[1])
        return np.where(inside, Polynomial(self.coefficients)(t), 0.0)

    def polynomial(self, t: np.ndarray | float) -> np.ndarray:
        """Return the fitted polynomial c(t) of eq. (34) without the segment cut."""
        return Polynomial(self.coefficients)(np.asarray(t, dtype=float))


@dataclass(frozen=True)
class Fit:
    """
    Outcome of the fit.

    :ivar function: the fitted c_k(t).
    :ivar order: polynomial order s used.
    :ivar e: eq. (33) residual sum of squares, (rad^2/(m^3 s))^2.
    :ivar relative_e: e / sum c_i^2, compared with the threshold.
    :ivar meets_threshold: relative_e <= threshold.
    :ivar used: mask of the samples used, shape (m,).
    :ivar beneficial: per sample, the fitted c is feasible there and beats c = 0, shape (m,).
    """

    function: CoefficientFunction
    order: int
    e: float
    relative_e: float
    meets_threshold: bool
    used: np.ndarray
    beneficial: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))


def fit_boundary_polynomial(t: np.ndarray, c: np.ndarray, order: int, t0: float, te: float
                            ) -> np.ndarray:
    """
    Least-squares polynomial of ``order`` through (t, c) with p(t0) = p(te) = 0.

    :param t: sample times, shape (m,), s.  :param c: values, shape (m,).
    :return: ascending monomial coefficients in t, shape (order + 1,).
    :raises ValueError: order < 2 (no free parameter) or too few samples.
    """
    if order < 2:
        raise ValueError('the order must be >= 2 to leave a free parameter under eq. (32)')
    if len(t) < order - 1:
        raise ValueError(f'{len(t)} samples cannot determine an order-{order} fit')
    span = te - t0
    tau = (np.asarray(t, dtype=float) - t0) / span
    basis = (tau * (1.0 - tau))[:, None] * tau[:, None] ** np.arange(order - 1)
    r, *_ = np.linalg.lstsq(basis, np.asarray(c, dtype=float), rcond=None)
    in_tau = Polynomial([0.0, 1.0, -1.0]) * Polynomial(r)
    in_t = in_tau(Polynomial([-t0 / span, 1.0 / span]))
    coefficients = np.zeros(order + 1)
    coefficients[:len(in_t.coef)] = in_t.coef
    return coefficients


def fit_coefficient_function(samples: SampleSet, *, t0: float, te: float, order: int = 5,
                             threshold: float = 1e-4, max_order: int | None = None) -> Fit:
    """Fit c_k(t) to sampled optima and cut it at the segment points (Section 3.3)."""
    used = samples.has_feasible & (samples.c != 0.0)
    t, c = samples.times[used], samples.c[used]
    max_order = order + 4 if max_order is None else max_order
    scale = float(np.sum(c**2)) or 1.0
    best = None
    for s in range(order, max_order + 1):
        if len(t) < s - 1:
            break
        coefficients = fit_boundary_polynomial(t, c, s, t0, te)
        e = float(np.sum((c - Polynomial(coefficients)(t))**2))
        if best is None or e < best[1]:
            best = (s, e, coefficients)
        if e / scale <= threshold:
            break
    if best is None:
        raise ValueError('no sample with a feasible non-zero optimum to fit')
    s, e, coefficients = best
    beneficial = _beneficial(samples, Polynomial(coefficients)(samples.times))
    segments = _segment_points(samples.times, beneficial, t0, te)
    return Fit(function=CoefficientFunction(coefficients=coefficients, segments=segments),
               order=s, e=e, relative_e=e / scale, meets_threshold=e / scale <= threshold,
               used=used, beneficial=beneficial)


def _beneficial(samples: SampleSet, fitted: np.ndarray) -> np.ndarray:
    """Whether the fitted value at each sample is feasible and beats c = 0 there (eq. 36)."""
    lo, hi = samples.feasible_interval[:, 0], samples.feasible_interval[:, 1]
    inside = samples.has_feasible & (fitted >= lo) & (fitted <= hi)
    jump = np.array([np.interp(fitted[j], samples.grid, samples.grid_jump_norm[:, j])
                     for j in range(len(samples.times))])
    return inside & (jump < samples.jump_norm_uncompensated)


def _segment_points(times: np.ndarray, beneficial: np.ndarray, t0: float, te: float
                    ) -> tuple[float, float]:
    """Bounds of the longest run of beneficial samples, stretched to t0/te at the ends."""
    if not beneficial.any():
        return (te, te)
    edges = np.diff(np.concatenate([[0], beneficial.astype(int), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    k = int(np.argmax(stops - starts))
    first, last = starts[k], stops[k]
    t_s1 = t0 if first == 0 else 0.5 * (times[first - 1] + times[first])
    t_s2 = te if last == len(times) - 1 else 0.5 * (times[last] + times[last + 1])
    return float(t_s1), float(t_s2)
