"""Forward kinematics, geometric Jacobians and their derivatives, batched over configurations.

Every function takes joint angles ``q`` of shape (..., n) in rad, where ``...`` is any batch
shape, and works on the whole batch at once.

For revolute joint i with unit axis z_i through the point o_i (both in the base frame; z_{i-1},
o_{i-1} of frame i-1 in the standard DH convention, z_i, o_i of frame i in the modified one) and
the end-effector point p_e, the geometric Jacobian columns are

    j_P,i = z_i x (p_e - o_i)     (position, m/rad),     j_O,i = z_i     (orientation, 1).

Their derivatives (the Jacobian's "Hessian") have the closed form

    d j_P,l / d q_i = z_i x j_P,l   (i <= l),      z_l x j_P,i   (i > l),
    d j_O,l / d q_i = z_i x z_l     (i <  l),      0             (i >= l).
"""

from dataclasses import dataclass

import numpy as np

from fault_tolerant_planner.core.arm_model import ArmModel
from fault_tolerant_planner.core.vector3 import cross


@dataclass(frozen=True)
class JointFrames:
    """Joint axes and points of a batch of configurations, in the base frame.

    :ivar axes: unit joint axes z_i, shape (..., n, 3).
    :ivar origins: a point o_i on each joint axis, shape (..., n, 3), m.
    :ivar end_effector: end-effector point p_e, shape (..., 3), m.
    :ivar rotation: orientation of the last frame, shape (..., 3, 3).
    """

    axes: np.ndarray
    origins: np.ndarray
    end_effector: np.ndarray
    rotation: np.ndarray


def link_transforms(model: ArmModel, q: np.ndarray) -> np.ndarray:
    """Homogeneous link transforms A_i(q_i) of every joint, shape (..., n, 4, 4) (m).

    Standard DH: A_i = Rz(theta_i + q_i) Tz(d_i) Tx(a_i) Rx(alpha_i);
    modified DH: A_i = Rx(alpha_i) Tx(a_i) Rz(theta_i + q_i) Tz(d_i) with the row's a, alpha
    being a_{i-1}, alpha_{i-1}.
    """
    theta = np.asarray(q, dtype=float) + model.theta
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(model.alpha), np.sin(model.alpha)
    a, d = model.a, model.d
    transforms = np.zeros(theta.shape + (4, 4))
    transforms[..., 3, 3] = 1.0
    if model.convention == 'standard':
        transforms[..., 0, 0] = ct
        transforms[..., 0, 1] = -st * ca
        transforms[..., 0, 2] = st * sa
        transforms[..., 0, 3] = a * ct
        transforms[..., 1, 0] = st
        transforms[..., 1, 1] = ct * ca
        transforms[..., 1, 2] = -ct * sa
        transforms[..., 1, 3] = a * st
        transforms[..., 2, 1] = sa
        transforms[..., 2, 2] = ca
        transforms[..., 2, 3] = d
    else:
        transforms[..., 0, 0] = ct
        transforms[..., 0, 1] = -st
        transforms[..., 0, 3] = a
        transforms[..., 1, 0] = st * ca
        transforms[..., 1, 1] = ct * ca
        transforms[..., 1, 2] = -sa
        transforms[..., 1, 3] = -sa * d
        transforms[..., 2, 0] = st * sa
        transforms[..., 2, 1] = ct * sa
        transforms[..., 2, 2] = ca
        transforms[..., 2, 3] = ca * d
    return transforms


def joint_frames(model: ArmModel, q: np.ndarray) -> JointFrames:
    """Compose the DH transforms of ``model`` at joint angles ``q`` (shape (..., n), rad)."""
    links = link_transforms(model, q)
    n = model.n_joints
    frames = np.empty(links.shape[:-3] + (n + 1, 4, 4))
    frames[..., 0, :, :] = np.eye(4)
    for i in range(n):
        frames[..., i + 1, :, :] = frames[..., i, :, :] @ links[..., i, :, :]
    # Joint i turns about z of frame i-1 (standard) or of frame i (modified).
    joints = frames[..., :-1, :, :] if model.convention == 'standard' else frames[..., 1:, :, :]
    last = frames[..., -1, :, :]
    return JointFrames(axes=joints[..., :3, 2], origins=joints[..., :3, 3],
                       end_effector=last[..., :3, 3] + last[..., :3, :3] @ model.tool,
                       rotation=last[..., :3, :3])


def forward_kinematics(model: ArmModel, q: np.ndarray) -> np.ndarray:
    """End-effector position p_e(q), shape (..., 3), m."""
    return joint_frames(model, q).end_effector


def end_effector_pose(model: ArmModel, q: np.ndarray) -> np.ndarray:
    """Homogeneous transform of the end-effector, shape (..., 4, 4) (rotation, position in m)."""
    frames = joint_frames(model, q)
    pose = np.zeros(frames.end_effector.shape[:-1] + (4, 4))
    pose[..., :3, :3] = frames.rotation
    pose[..., :3, 3] = frames.end_effector
    pose[..., 3, 3] = 1.0
    return pose


def position_jacobian_from_frames(frames: JointFrames) -> np.ndarray:
    """Position Jacobian J_P with columns z_i x (p_e - o_i), shape (..., 3, n), m/rad."""
    lever = frames.end_effector[..., None, :] - frames.origins
    return np.swapaxes(cross(frames.axes, lever), -1, -2)


def position_jacobian(model: ArmModel, q: np.ndarray) -> np.ndarray:
    """Position Jacobian J_P(q) = d p_e / d q, shape (..., 3, n), m/rad (the paper's J, r = 3)."""
    return position_jacobian_from_frames(joint_frames(model, q))


def geometric_jacobian(model: ArmModel, q: np.ndarray) -> np.ndarray:
    """Geometric Jacobian [J_P; J_O] in the base frame, shape (..., 6, n) (m/rad over 1)."""
    frames = joint_frames(model, q)
    return np.concatenate(
        [position_jacobian_from_frames(frames), np.swapaxes(frames.axes, -1, -2)], axis=-2)


def position_jacobian_derivative(frames: JointFrames, jacobian: np.ndarray) -> np.ndarray:
    """Derivatives H[..., :, l, i] = d j_P,l / d q_i of the position Jacobian.

    :param frames: joint frames of the configurations.
    :param jacobian: position Jacobian of the same configurations, shape (..., 3, n), m/rad.
    :return: shape (..., 3, n, n), m/rad^2; axis -2 is the column l, axis -1 the joint i.
    """
    columns = np.swapaxes(jacobian, -1, -2)                     # (..., n, 3): j_l
    axes = frames.axes
    # z_i x j_l for every (l, i), then pick i <= l from it and z_l x j_i for i > l.
    axis_cross_column = cross(axes[..., None, :, :], columns[..., :, None, :])
    n = columns.shape[-2]
    upper = np.arange(n)[:, None] < np.arange(n)[None, :]     # (l, i) with i > l
    derivative = np.where(upper[..., None], np.swapaxes(axis_cross_column, -2, -3),
                          axis_cross_column)
    return np.moveaxis(derivative, -1, -3)


def orientation_jacobian_derivative(frames: JointFrames) -> np.ndarray:
    """Derivatives d j_O,l / d q_i = z_i x z_l for i < l, else 0; shape (..., 3, n, n), 1/rad."""
    axes = frames.axes
    n = axes.shape[-2]
    products = cross(axes[..., None, :, :], axes[..., :, None, :])   # [l, i] = z_i x z_l
    lower = np.arange(n)[None, :] < np.arange(n)[:, None]          # (l, i) with i < l
    return np.moveaxis(np.where(lower[..., None], products, 0.0), -1, -3)
