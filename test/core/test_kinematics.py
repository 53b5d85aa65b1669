"""Jacobians and their derivatives against central finite differences; reduced Jacobians."""

from fault_tolerant_planner.core import kinematics as kin
from fault_tolerant_planner.core.joint_lock import healthy_mask, pad_locked, reduced_jacobian
import numpy as np
import pytest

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


def _random_rigid(rng, count):
    from fault_tolerant_planner.core.urdf_chain import origin_transform
    return np.array([origin_transform(rng.uniform(-0.4, 0.4, 3), rng.uniform(-3, 3, 3))
                     for _ in range(count)])


def test_general_links_match_their_definition():
    # A_i = B_i Rot(k_i, theta_i + q_i) F_i with any B, k, F: the model keeps it z-aligned,
    # and the chain, the tip pose and the Jacobian are those of the definition.
    from fault_tolerant_planner.core.arm_model import ArmModel
    from fault_tolerant_planner.core.link_table import LinkTable, rotation_about
    rng = np.random.default_rng(31)
    n = 6
    axes = rng.normal(size=(n, 3))
    axes[0] = [0.0, 0.0, -1.0]
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    table = LinkTable(before=_random_rigid(rng, n), axes=axes, after=_random_rigid(rng, n))
    theta = rng.uniform(-1, 1, n)
    model = ArmModel(name='general', convention='urdf', joint_names=[f'j{i}' for i in range(n)],
                     theta=theta, links=table, tool=[0.05, 0.1, -0.2])
    assert model.link_table.z_aligned
    for q in rng.uniform(-np.pi, np.pi, (8, n)):
        pose = np.eye(4)
        for i in range(n):
            pose = pose @ table.before[i] @ rotation_about(axes[i], theta[i] + q[i]) \
                @ table.after[i]
        want = pose.copy()
        want[:3, 3] = pose[:3, 3] + pose[:3, :3] @ [0.05, 0.1, -0.2]
        np.testing.assert_allclose(kin.end_effector_pose(model, q), want, atol=1e-14)
        numeric = _numeric(lambda x: kin.forward_kinematics(model, x), q)
        np.testing.assert_allclose(kin.position_jacobian(model, q), numeric, atol=1e-8)
    # Aligning an aligned model changes nothing.
    again = ArmModel(name='again', convention='urdf', joint_names=model.joint_names,
                     theta=theta, links=model.links, tool=model.tool,
                     tip_rotation=model.tip_rotation)
    np.testing.assert_array_equal(again.links.before, model.links.before)
    np.testing.assert_array_equal(again.tool, model.tool)


def test_dh_links_from_the_general_form_are_exact(arm, configurations):
    # The classical entries: ct, -st ca, st sa, a ct / st, ct ca, -ct sa, a st / 0, sa, ca, d.
    t = configurations + arm.theta
    ct, st, ca, sa = np.cos(t), np.sin(t), np.cos(arm.alpha), np.sin(arm.alpha)
    zero = np.zeros_like(ct)
    rows = [[ct, -st * ca, st * sa, arm.a * ct], [st, ct * ca, -ct * sa, arm.a * st],
            [zero, sa + zero, ca + zero, arm.d + zero], [zero, zero, zero, zero + 1]]
    classical = np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)
    np.testing.assert_array_equal(kin.link_transforms(arm, configurations), classical)


def test_modified_dh_without_tool_gets_its_last_axis_on_the_origin_only_path(
        arm, configurations):
    from fault_tolerant_planner.core.arm_model import ArmModel
    modified = ArmModel(name='m', convention='modified', joint_names=arm.joint_names,
                        theta=arm.theta, d=arm.d, a=arm.a, alpha=[0.3, -1, 0, 0.2, 1.5, -1.5, 0.7])
    frames = kin.frame_chain(modified, configurations, last_rotation=False,
                             out=np.full((8, 3, 4, 24), np.nan))
    axes, origins, end = kin.chain_axes(modified, frames)
    full = kin.joint_frames(modified, configurations)
    np.testing.assert_allclose(np.moveaxis(axes, -1, 0), full.axes, atol=1e-15)
    np.testing.assert_allclose(np.moveaxis(origins, -1, 0), full.origins, atol=1e-15)
    np.testing.assert_allclose(end.T, full.end_effector, atol=1e-15)
