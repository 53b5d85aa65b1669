"""
Forward kinematics, geometric Jacobians and their derivatives, batched over configurations.

Every function takes joint angles ``q`` of shape (..., n) in rad, where ``...`` is any batch
shape, and works on the whole batch at once.

The link transforms A_i(q_i) of DH tables and URDF chains alike come from the model's link form
(:mod:`link_table`) as A_i = C_i cos(theta_i + q_i) + S_i sin(theta_i + q_i) + K_i. For revolute
joint i with unit axis z_i through the point o_i (both in the base frame; z_{i-1}, o_{i-1} of
frame i-1 in the standard DH convention, z_i, o_i of frame i in the modified one and in the
z-aligned form of every other chain) and the end-effector point p_e, the geometric Jacobian
columns are

    j_P,i = z_i x (p_e - o_i)     (position, m/rad),     j_O,i = z_i     (orientation, 1).

Their derivatives (the Jacobian's "Hessian") have the closed form

    d j_P,l / d q_i = z_i x j_P,l   (i <= l),      z_l x j_P,i   (i > l),
    d j_O,l / d q_i = z_i x z_l     (i <  l),      0             (i >= l).

The frames are composed by :func:`frame_chain` with the batch on the last axis, so that every
operation works on contiguous runs of the batch; :func:`joint_frames` returns them batch-first.
"""

from dataclasses import dataclass
import math
import threading
import weakref

from fault_tolerant_planner.core.arm_model import ArmModel, Convention
from fault_tolerant_planner.core.link_table import link_basis, LinkTable
from fault_tolerant_planner.core.vector3 import cross
import numpy as np


@dataclass(frozen=True)
class JointFrames:
    """
    Joint axes and points of a batch of configurations, in the base frame.

    :ivar axes: unit joint axes z_i, shape (..., n, 3).
    :ivar origins: a point o_i on each joint axis, shape (..., n, 3), m.
    :ivar end_effector: end-effector point p_e, shape (..., 3), m.
    :ivar rotation: orientation of the end-effector, the last frame's turned by the model's
        ``tip_rotation``, shape (..., 3, 3).
    """

    axes: np.ndarray
    origins: np.ndarray
    end_effector: np.ndarray
    rotation: np.ndarray


@dataclass(frozen=True)
class ChainConstants:
    """
    Per-model constants of the frame chain, computed once per model.

    Every link transform is A_i = C_i c_i + S_i s_i + K_i with c_i, s_i the cosine and sine of
    theta_i + q_i and three constant matrices (:func:`link_table.link_basis`). For DH rows
    every entry has at most one of the three coefficients non-zero, so the products below are
    exactly the entries of :func:`link_transforms`.

    :ivar theta: joint angle offsets, shape (n,), rad.
    :ivar basis: coefficients (C, S, K) of A_i[r, col] at [i, 4 r + col], shape (n, 16, 3)
        (m for the translation column).
    :ivar standard: joint i turns about z_{i-1} through o_{i-1} (standard DH; True), or about
        z_i through o_i (modified DH and z-aligned chains; False).
    :ivar tool: end-effector point in the last frame (m), or None when it is the origin.
    :ivar tip_rotation: end-effector orientation in the last frame, or None when identity.
    """

    theta: np.ndarray
    basis: np.ndarray
    standard: bool
    tool: tuple | None
    tip_rotation: np.ndarray | None = None


_CONSTANTS: dict = {}
_WORKSPACE = threading.local()


def workspace(name: str, shape: tuple[int, ...]) -> np.ndarray:
    """
    Return a scratch array of ``shape``, reused by later calls with the same ``name``.

    Reusing memory avoids the page faults that fresh large arrays cost on every call. The
    contents are undefined, and the array is overwritten by the next call in the same thread:
    it must not be returned or kept. Arrays above ``_WORKSPACE_LIMIT`` elements are not kept.
    """
    size = math.prod(shape)
    storage = getattr(_WORKSPACE, name, None)
    if storage is None or storage.size < size:
        if size > _WORKSPACE_LIMIT:
            return np.empty(shape)
        storage = np.empty(max(size, 1024))
        setattr(_WORKSPACE, name, storage)
    return storage[:size].reshape(shape)


_WORKSPACE_LIMIT = 1 << 20


def chain_constants(model: ArmModel) -> ChainConstants:
    """
    Return the :class:`ChainConstants` of ``model``, cached while the model lives.

    Models are treated as immutable: their arrays must not be changed in place.
    """
    key = id(model)
    entry = _CONSTANTS.get(key)
    if entry is not None and entry[0]() is model:
        return entry[1]
    n = model.n_joints
    table = model.link_table
    standard = model.convention == Convention.STANDARD
    if not _axis_layout_holds(table, standard):
        raise ValueError(f'{model.name}: links are neither standard DH nor z-aligned')
    basis = np.ascontiguousarray(link_basis(table).reshape(n, 16, 3))
    tool = tuple(model.tool.tolist()) if np.any(model.tool != 0.0) else None
    rotation = (None if np.array_equal(model.tip_rotation, np.eye(3))
                else model.tip_rotation.copy())
    constants = ChainConstants(theta=model.theta.copy(), basis=basis, standard=standard,
                               tool=tool, tip_rotation=rotation)

    def forget(ref, key=key):
        if _CONSTANTS.get(key, (None,))[0] is ref:
            del _CONSTANTS[key]

    _CONSTANTS[key] = (weakref.ref(model, forget), constants)
    return constants


def _axis_layout_holds(table: LinkTable, standard: bool) -> bool:
    """
    Check that every joint turns about z of a frame of the chain, through its origin.

    Standard: k_i = z, B_i = I (frame i-1). Otherwise: k_i = z and F_i a shift along z
    (frame i; modified DH rows and z-aligned links).
    """
    if not np.all(table.axes == [0.0, 0.0, 1.0]):
        return False
    if standard:
        return bool(np.all(table.before == np.eye(4)))
    slide = table.after.copy()
    slide[:, 2, 3] = 0.0
    return bool(np.all(slide == np.eye(4)))


def link_transforms(model: ArmModel, q: np.ndarray) -> np.ndarray:
    """
    Homogeneous link transforms A_i(q_i) of every joint, shape (..., n, 4, 4) (m).

    A_i = B_i Rot(k_i, theta_i + q_i) F_i (:mod:`link_table`). Standard DH:
    A_i = Rz(theta_i + q_i) Tz(d_i) Tx(a_i) Rx(alpha_i); modified DH:
    A_i = Rx(alpha_i) Tx(a_i) Rz(theta_i + q_i) Tz(d_i) with the row's a, alpha being
    a_{i-1}, alpha_{i-1}; URDF chains: A_i = B_i Rz(q_i) in their z-aligned form.
    """
    constants = chain_constants(model)
    theta = np.asarray(q, dtype=float) + constants.theta
    trig = np.stack([np.cos(theta), np.sin(theta), np.ones_like(theta)], axis=-1)
    links = np.einsum('nek,...nk->...ne', constants.basis, trig)
    return links.reshape(links.shape[:-1] + (4, 4))


def frame_chain(model: ArmModel, q: np.ndarray, *, last_rotation: bool = True,
                out: np.ndarray | None = None) -> np.ndarray:
    """
    Frames T_0..T_n of B configurations with the batch last, shape (n + 1, 3, 4, B).

    ``T[i, :, :3, b]`` is the rotation and ``T[i, :, 3, b]`` the origin (m) of frame i of
    configuration b; T_0 is the base frame.

    :param q: joint angles, shape (B, n), rad.
    :param last_rotation: compute the rotation of frame n too; without it, and if the model
        has no tool offset and is standard DH, only the origin of frame n is computed.
    :param out: array of shape (n + 1, 3, 4, B) to write the frames to (default: a new one).
    """
    constants = chain_constants(model)
    batch, n = q.shape
    trig = workspace('trig', (n, 3, batch))
    theta = q.T + constants.theta[:, None]
    np.cos(theta, out=trig[:, 0])
    np.sin(theta, out=trig[:, 1])
    trig[:, 2] = 1.0
    # For DH rows each entry has one non-zero term, so this product is exact.
    links = np.matmul(constants.basis, trig, out=workspace('links', (n, 16, batch)))
    links = links.reshape(n, 4, 4, batch)
    frames = np.empty((n + 1, 3, 4, batch)) if out is None else out
    frames[0] = 0.0
    frames[0, 0, 0] = frames[0, 1, 1] = frames[0, 2, 2] = 1.0
    frames[1] = links[0, :3]
    # Joints about z_i of frame i need the rotation of frame n for the last axis.
    origin_only = not last_rotation and constants.tool is None and constants.standard
    for i in range(1, n):
        if i == n - 1 and origin_only:
            np.einsum('rkb,kb->rb', frames[i], links[i, :, 3], out=frames[i + 1, :, 3])
        else:
            np.einsum('rkb,kcb->rcb', frames[i], links[i], out=frames[i + 1])
    return frames


def _end_effector(constants: ChainConstants, last: np.ndarray) -> np.ndarray:
    """p_e = o_n + R_n tool from the last frame (shape (3, 4, B)), shape (3, B), m."""
    if constants.tool is None:
        return last[:, 3]
    tool = np.array(constants.tool)
    return last[:, 3] + np.einsum('rkb,k->rb', last[:, :3], tool)


def chain_axes(model: ArmModel, frames: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return joint axes, joint origins and end-effector point from :func:`frame_chain`.

    :return: z_i and o_i, shape (n, 3, B) each, and p_e, shape (3, B) (m).
    """
    constants = chain_constants(model)
    joints = frames[:-1] if constants.standard else frames[1:]
    return joints[:, :, 2], joints[:, :, 3], _end_effector(constants, frames[-1])


def joint_frames(model: ArmModel, q: np.ndarray) -> JointFrames:
    """Compose the link transforms of ``model`` at joint angles ``q`` (shape (..., n), rad)."""
    q = np.asarray(q, dtype=float)
    shape, n = q.shape[:-1], q.shape[-1]
    frames = frame_chain(model, q.reshape(-1, n))
    axes, origins, end = chain_axes(model, frames)

    def batch_first(values, tail):
        return np.ascontiguousarray(np.moveaxis(values, -1, 0)).reshape(shape + tail)

    rotation = _tip_rotation(chain_constants(model), batch_first(frames[-1, :, :3], (3, 3)))
    return JointFrames(axes=batch_first(axes, (n, 3)), origins=batch_first(origins, (n, 3)),
                       end_effector=batch_first(end, (3,)), rotation=rotation)


def _tip_rotation(constants: ChainConstants, last: np.ndarray) -> np.ndarray:
    """End-effector orientation R_n tip_rotation from the last frame's R_n, (..., 3, 3)."""
    return last if constants.tip_rotation is None else last @ constants.tip_rotation


def forward_kinematics(model: ArmModel, q: np.ndarray) -> np.ndarray:
    """End-effector position p_e(q), shape (..., 3), m."""
    q = np.asarray(q, dtype=float)
    shape, n = q.shape[:-1], q.shape[-1]
    frames = frame_chain(model, q.reshape(-1, n), last_rotation=False)
    end = _end_effector(chain_constants(model), frames[-1])
    return np.ascontiguousarray(end.T).reshape(shape + (3,))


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
    """
    Return the derivatives H[..., :, l, i] = d j_P,l / d q_i of the position Jacobian.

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
    """Return d j_O,l / d q_i = z_i x z_l for i < l, else 0; shape (..., 3, n, n), 1/rad."""
    axes = frames.axes
    n = axes.shape[-2]
    products = cross(axes[..., None, :, :], axes[..., :, None, :])   # [l, i] = z_i x z_l
    lower = np.arange(n)[None, :] < np.arange(n)[:, None]          # (l, i) with i < l
    return np.moveaxis(np.where(lower[..., None], products, 0.0), -1, -3)
