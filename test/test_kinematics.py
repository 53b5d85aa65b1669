"""Jacobians and their derivatives against central finite differences; reduced Jacobians."""

import numpy as np
import pytest

from fault_tolerant_planner.core import kinematics as kin
from fault_tolerant_planner.core.joint_lock import healthy_mask, pad_locked, reduced_jacobian

STEP = 1e-6


def _numeric(function, q):
    columns = [(function(q + STEP * e) - function(q - STEP * e)) / (2 * STEP)
               for e in np.eye(len(q))]
    return np.stack(columns, axis=-1)


def test_position_jacobian_is_the_derivative_of_forward_kinematics(arm, configurations):
    jacobians = kin.position_jacobian(arm, configurations)
    assert jacobians.shape == (24, 3, 7)
    for q, jacobian in zip(configurations, jacobians):
        numeric = _numeric(lambda x: kin.forward_kinematics(arm, x), q)
        np.testing.assert_allclose(jacobian, numeric, atol=1e-7)


def test_geometric_jacobian_orientation_rows(arm, configurations):
    # Angular velocity from the rotation matrix derivative: skew(w) = dR/dq_i R^T.
    for q in configurations[:6]:
        full = kin.geometric_jacobian(arm, q)
        assert full.shape == (6, 7)
        rotation = kin.end_effector_pose(arm, q)[:3, :3]
        for i in range(7):
            e = np.eye(7)[i] * STEP
            d_rot = (kin.end_effector_pose(arm, q + e)[:3, :3]
                     - kin.end_effector_pose(arm, q - e)[:3, :3]) / (2 * STEP)
            skew = d_rot @ rotation.T
            omega = np.array([skew[2, 1], skew[0, 2], skew[1, 0]])
            np.testing.assert_allclose(full[3:, i], omega, atol=1e-7)


def test_jacobian_derivatives_match_finite_differences(arm, configurations):
    for q in configurations[:8]:
        frames = kin.joint_frames(arm, q)
        jac = kin.position_jacobian_from_frames(frames)
        derivative = kin.position_jacobian_derivative(frames, jac)
        numeric = _numeric(lambda x: kin.position_jacobian(arm, x), q)
        np.testing.assert_allclose(derivative, numeric, atol=1e-6)
        orientation = kin.orientation_jacobian_derivative(frames)
        numeric = _numeric(lambda x: kin.geometric_jacobian(arm, x)[3:], q)
        np.testing.assert_allclose(orientation, numeric, atol=1e-7)


def test_ssrms_wrist_roll_does_not_move_the_point(arm, configurations):
    # Frame 7's origin lies on joint 7's axis (a_7 = 0), so column 7 is zero (Table 3 row 7).
    np.testing.assert_allclose(kin.position_jacobian(arm, configurations)[..., 6], 0,
                               atol=1e-12)


@pytest.mark.parametrize('locked', [(), (1,), (0, 4)])
def test_reduced_jacobian_and_padding(arm, configurations, locked):
    jac = kin.position_jacobian(arm, configurations)
    reduced = reduced_jacobian(jac, locked)
    mask = healthy_mask(7, locked)
    assert reduced.shape == (24, 3, 7 - len(locked))
    np.testing.assert_array_equal(reduced, jac[..., mask])
    padded = pad_locked(np.ones((24, mask.sum())), mask)
    np.testing.assert_array_equal(padded[:, list(locked)], 0.0)
    assert padded.sum() == 24 * mask.sum()


def test_locked_index_out_of_range():
    with pytest.raises(ValueError, match='out of range'):
        healthy_mask(7, [7])
