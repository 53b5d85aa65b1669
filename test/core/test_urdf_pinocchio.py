"""
URDF chains against an independent library (pinocchio): tip FK, position Jacobian, w, grad w.

Pinocchio parses the same URDF files with its own parser (urdfdom) and computes the kinematics
with its own algorithms, so agreement checks the chain extraction and the link form together.
"""

from fault_tolerant_planner.core import kinematics as kin
from fault_tolerant_planner.core.arm_file import load_arm_model
from fault_tolerant_planner.core.joint_lock import healthy_mask
from fault_tolerant_planner.core.manipulability import (
    manipulability, manipulability_with_gradient)
from fault_tolerant_planner.core.resolved_rate import rate_terms
from fault_tolerant_planner.core.urdf_chain import parse_urdf
import numpy as np
import pytest
from urdf_support import CONFIG, configurations_within_limits, load_test_arm, URDF_ARMS

pin = pytest.importorskip('pinocchio', reason='pinocchio (PyPI "pin", requirements-test.txt) '
                          'is not importable here')

TOLERANCE = 1e-9  # m, and m/rad per Jacobian entry
STEP = 1e-6


def _pinocchio_tip(model, path, configurations):
    """Tip positions (B, 3) and position Jacobians (B, 3, n) computed by pinocchio."""
    robot = pin.buildModelFromUrdf(str(path))
    data = robot.createData()
    frame = robot.getFrameId(model.tip_link)
    joints = [robot.joints[robot.getJointId(name)] for name in model.joint_names]
    positions, jacobians = [], []
    for q in configurations:
        vector = pin.neutral(robot)
        for joint, angle in zip(joints, q):
            # Continuous joints are (cos, sin) pairs in pinocchio's configuration vector.
            vector[joint.idx_q:joint.idx_q + joint.nq] = (
                [np.cos(angle), np.sin(angle)] if joint.nq == 2 else [angle])
        pin.forwardKinematics(robot, data, vector)
        pin.updateFramePlacements(robot, data)
        positions.append(data.oMf[frame].translation.copy())
        full = pin.computeFrameJacobian(robot, data, vector, frame, pin.LOCAL_WORLD_ALIGNED)
        jacobians.append(np.stack([full[:3, joint.idx_v] for joint in joints], axis=-1))
    return np.array(positions), np.array(jacobians)


@pytest.mark.parametrize('name', sorted(URDF_ARMS))
def test_tip_and_position_jacobian_agree_with_pinocchio(name):
    model = load_test_arm(name)
    configurations = configurations_within_limits(model, 100, seed=12)
    positions, jacobians = _pinocchio_tip(model, URDF_ARMS[name][0], configurations)
    np.testing.assert_allclose(kin.forward_kinematics(model, configurations), positions,
                               rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(kin.position_jacobian(model, configurations), jacobians,
                               rtol=0, atol=TOLERANCE)
    # Both paths of the frame chain: the origin-only one above and the full one.
    frames = kin.joint_frames(model, configurations)
    np.testing.assert_allclose(frames.end_effector, positions, rtol=0, atol=TOLERANCE)


def test_the_checked_arms_are_what_they_claim():
    panda, iiwa, odd = (load_test_arm(name) for name in ('panda', 'iiwa14', 'odd_chain'))
    assert panda.n_joints == iiwa.n_joints == 7 and odd.n_joints == 6
    # Panda at zero: flange 0.107 m + TCP 0.1034 m below link 7 at x = 0.088 m, z = 0.333 +
    # 0.316 + 0.384 m (Franka's published kinematics).
    np.testing.assert_allclose(kin.forward_kinematics(panda, np.zeros(7)),
                               [0.088, 0.0, 0.333 + 0.316 + 0.384 - 0.107 - 0.1034],
                               atol=1e-12)
    # The odd chain: unnormalised axes off the coordinate axes, rpy offsets, fixed joints
    # inside the chain and after it, a continuous joint.
    robot = parse_urdf(URDF_ARMS['odd_chain'][0].read_text())
    joints = {joint.name: joint for joint in robot.joints}
    odd_axes = [name for name in odd.joint_names if joints[name].axis is not None
                and np.count_nonzero(joints[name].axis) > 1]
    assert len(odd_axes) >= 3 and joints['j2'].axis == [1.0, -2.0, 0.5]
    assert all(any(joints[name].origin.rpy) for name in odd.joint_names)
    assert {joints[name].type for name in ('flange', 'spacer', 'adapter', 'tool_mount')} == {
        'fixed'}
    assert joints['j3'].type == 'continuous'


@pytest.mark.parametrize('name', ['iiwa14', 'odd_chain'])
@pytest.mark.parametrize('locked', [(), (2,)])
def test_manipulability_and_gradient_match_finite_differences(name, locked):
    model = load_test_arm(name)
    n = model.n_joints
    mask = healthy_mask(n, locked)
    configurations = configurations_within_limits(model, 12, seed=5)

    def w(q):
        return manipulability(kin.position_jacobian(model, q)[..., mask])

    frames = kin.joint_frames(model, configurations)
    jacobian = kin.position_jacobian_from_frames(frames)
    np.testing.assert_allclose(
        kin.position_jacobian_derivative(frames, jacobian),
        np.stack([(kin.position_jacobian(model, configurations + STEP * e)
                   - kin.position_jacobian(model, configurations - STEP * e)) / (2 * STEP)
                  for e in np.eye(n)], axis=-1), rtol=0, atol=1e-7)
    hessian = kin.position_jacobian_derivative(frames, jacobian)[..., mask, :][..., mask]
    general = manipulability_with_gradient(jacobian[..., mask], hessian)
    terms = rate_terms(model, configurations, np.zeros(3), mask)
    for k, q in enumerate(configurations):
        numeric = np.array([(w(q + STEP * e) - w(q - STEP * e)) / (2 * STEP)
                            for e in np.eye(n)[mask]])
        scale = np.abs(numeric).max()
        np.testing.assert_allclose(general.gradient[k], numeric, rtol=0, atol=1e-6 * scale)
        np.testing.assert_allclose(general.w[k], np.sqrt(np.linalg.det(
            jacobian[k][:, mask] @ jacobian[k][:, mask].T)), rtol=1e-10)
    # The rate law's O(n) closed form (batched) gives the same w and grad w: its null term
    # with zero task velocity is (I - J^+ J) grad w.
    np.testing.assert_allclose(terms.w, general.w, rtol=1e-10)
    pinv = general.pseudoinverse
    projected = general.gradient - np.einsum(
        'bia,baj,bj->bi', pinv, jacobian[..., mask], general.gradient)
    np.testing.assert_allclose(terms.null[..., mask], projected, rtol=0,
                               atol=1e-9 * np.abs(projected).max())


def test_paper_arm_exported_as_urdf_agrees_with_pinocchio(arm):
    # The DH model itself against pinocchio on config/ssrms_arm.urdf (continuous joints).
    path = CONFIG / 'ssrms_arm.urdf'
    exported = load_arm_model(path)
    configurations = np.random.default_rng(13).uniform(-np.pi, np.pi, (100, 7))
    positions, jacobians = _pinocchio_tip(exported, path, configurations)
    np.testing.assert_allclose(kin.forward_kinematics(arm, configurations), positions,
                               rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(kin.position_jacobian(arm, configurations), jacobians,
                               rtol=0, atol=TOLERANCE)
