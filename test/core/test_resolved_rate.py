"""Resolved-rate terms: task tracking, null-space invariants and locked joints."""

from fault_tolerant_planner.core import kinematics as kin
from fault_tolerant_planner.core.joint_lock import healthy_mask
from fault_tolerant_planner.core.resolved_rate import rate_terms
import numpy as np
import pytest


@pytest.mark.parametrize('locked', [(), (1,), (2,), (0, 6)])
def test_task_term_tracks_and_null_term_is_invisible(arm, configurations, locked):
    mask = healthy_mask(7, locked)
    xd = np.random.default_rng(3).normal(size=(24, 3)) * 0.1
    terms = rate_terms(arm, configurations, xd, mask)
    jac = kin.position_jacobian(arm, configurations)
    # J (J^+ xd) = xd and J (I - J^+ J) grad w = 0 with the reduced Jacobian.
    np.testing.assert_allclose(np.einsum('bij,bj->bi', jac, terms.task), xd, atol=1e-12)
    null_motion = np.einsum('bij,bj->bi', jac, terms.null)
    assert np.abs(null_motion).max() < 1e-10 * np.abs(terms.null).max()
    np.testing.assert_array_equal(terms.task[:, list(locked)], 0.0)
    np.testing.assert_array_equal(terms.null[:, list(locked)], 0.0)


def test_projector_against_numpy_pinv(arm, configurations):
    mask = healthy_mask(7, (1,))
    terms = rate_terms(arm, configurations, np.array([0.1, -0.2, 0.05]), mask)
    frames = kin.joint_frames(arm, configurations)
    jac = kin.position_jacobian_from_frames(frames)[..., mask]
    hessian = kin.position_jacobian_derivative(frames, kin.position_jacobian_from_frames(
        frames))[..., mask, :][..., mask]
    for k in range(len(configurations)):
        pinv = np.linalg.pinv(jac[k])
        projector = np.eye(6) - pinv @ jac[k]
        np.testing.assert_allclose(projector @ projector, projector, atol=1e-12)
        np.testing.assert_allclose(jac[k] @ projector, 0, atol=1e-12)
        w = np.sqrt(np.linalg.det(jac[k] @ jac[k].T))
        grad = w * np.einsum('la,ali->i', pinv, hessian[k])
        np.testing.assert_allclose(terms.null[k, mask], projector @ grad, rtol=1e-9,
                                   atol=1e-9)
        np.testing.assert_allclose(terms.task[k, mask], pinv @ [0.1, -0.2, 0.05], atol=1e-12)


def test_command_is_affine_in_c(arm, configurations):
    terms = rate_terms(arm, configurations, np.ones(3) * 0.05, healthy_mask(7))
    c = np.linspace(-1e-3, 1e-3, 24)
    np.testing.assert_allclose(terms.command(c), terms.task + c[:, None] * terms.null)
