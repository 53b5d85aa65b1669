"""Manipulability and its gradient: finite differences, singular values, the 3x3 inverse."""

from fault_tolerant_planner.core import kinematics as kin
from fault_tolerant_planner.core.joint_lock import healthy_mask
from fault_tolerant_planner.core.manipulability import (
    gram_inverse_and_det, manipulability, manipulability_with_gradient)
from fault_tolerant_planner.core.resolved_rate import rate_terms
import numpy as np
import pytest

STEP = 1e-6


def _w(arm, q, mask):
    return manipulability(kin.position_jacobian(arm, q)[..., mask])


@pytest.mark.parametrize('locked', [(), (1,), (3,), (0, 5)])
def test_gradient_matches_central_differences(arm, configurations, locked):
    mask = healthy_mask(7, locked)
    terms = rate_terms(arm, configurations, np.zeros(3), mask)
    frames = kin.joint_frames(arm, configurations)
    jac = kin.position_jacobian_from_frames(frames)
    hessian = kin.position_jacobian_derivative(frames, jac)[..., mask, :][..., mask]
    general = manipulability_with_gradient(jac[..., mask], hessian)
    for k, q in enumerate(configurations):
        numeric = np.array([(_w(arm, q + STEP * e, mask) - _w(arm, q - STEP * e, mask))
                            / (2 * STEP) for e in np.eye(7)[mask]])
        scale = np.abs(numeric).max()
        np.testing.assert_allclose(general.gradient[k], numeric, rtol=0, atol=1e-6 * scale)
        np.testing.assert_allclose(general.w[k], _w(arm, q, mask), rtol=1e-12)
    # The O(n) closed form used by the rate law equals the Hessian contraction.
    np.testing.assert_allclose(terms.w, general.w, rtol=1e-12)


def test_manipulability_is_the_product_of_singular_values(arm, configurations):
    jac = kin.position_jacobian(arm, configurations)
    np.testing.assert_allclose(manipulability(jac),
                               np.prod(np.linalg.svd(jac, compute_uv=False), axis=-1),
                               rtol=1e-10)


def test_gram_inverse(configurations):
    rng = np.random.default_rng(1)
    for size in (3, 6):
        m = rng.normal(size=(10, size, 8))
        gram = m @ np.swapaxes(m, -1, -2)
        inverse, det = gram_inverse_and_det(gram)
        np.testing.assert_allclose(inverse @ gram, np.broadcast_to(np.eye(size), gram.shape),
                                   atol=1e-9)
        np.testing.assert_allclose(det, np.linalg.det(gram), rtol=1e-10)


def test_singular_jacobian_gives_nan_not_an_error():
    # A rank-1 Jacobian: every column the same.
    singular = np.zeros((2, 3, 4))
    singular[:, 0, :] = 1.0
    m = manipulability_with_gradient(singular, np.zeros((2, 3, 4, 4)))
    assert np.all(np.isnan(m.w))
