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

The frames are composed by :func:`frame_chain` with the batch on the last axis, so that every
operation works on contiguous runs of the batch; :func:`joint_frames` returns them batch-first.
"""

from dataclasses import dataclass
import math
import threading
import weakref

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


@dataclass(frozen=True)
class ChainConstants:
    """Per-model constants of the frame chain, computed once per model.

    Every entry of a link transform A_i is c_i k_c + s_i k_s + k_1 with c_i, s_i the cosine
    and sine of theta_i + q_i and at most one of the three coefficients non-zero, so the
    products below are exactly the entries of :func:`link_transforms`.

    :ivar theta: joint angle offsets, shape (n,), rad.
    :ivar basis: coefficients (k_c, k_s, k_1) of A_i[r, col] at [i, 4 r + col], shape
        (n, 16, 3) (m for the translation column).
    :ivar standard: standard (True) or modified (False) DH.
    :ivar tool: end-effector point in the last frame (m), or None when it is the origin.
    """

    theta: np.ndarray
    basis: np.ndarray
    standard: bool
    tool: tuple | None


_CONSTANTS: dict = {}
_WORKSPACE = threading.local()


def workspace(name: str, shape: tuple[int, ...]) -> np.ndarray:
    """Return a scratch array of ``shape``, reused by later calls with the same ``name``.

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


def _link_entries(model: ArmModel, ct, st) -> list:
    """Entries of A_i as a row-major 4 x 4 nested list from cos/sin of the joint angles."""
    ca, sa = np.cos(model.alpha), np.sin(model.alpha)
    a, d = model.a, model.d
    zero, one = np.zeros_like(ct), np.ones_like(ct)
    if model.convention == 'standard':
        rows = [[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st],
                [zero, sa + zero, ca + zero, d + zero]]
    else:
        rows = [[ct, -st, zero, a + zero], [st * ca, ct * ca, -sa + zero, -sa * d + zero],
                [st * sa, ct * sa, ca + zero, ca * d + zero]]
    return rows + [[zero, zero, zero, one]]


def chain_constants(model: ArmModel) -> ChainConstants:
    """Return the :class:`ChainConstants` of ``model``, cached while the model lives.

    Models are treated as immutable: their arrays must not be changed in place.
    """
    key = id(model)
    entry = _CONSTANTS.get(key)
    if entry is not None and entry[0]() is model:
        return entry[1]
    n = model.n_joints
    zeros, ones = np.zeros(n), np.ones(n)
    at = [np.array(_link_entries(model, c, s), dtype=float) for c, s in
          ((zeros, zeros), (ones, zeros), (zeros, ones))]           # each (4, 4, n)
    constant = at[0]
    basis = np.stack([at[1] - constant, at[2] - constant, constant], axis=-1)  # (4, 4, n, 3)
    basis = np.ascontiguousarray(np.moveaxis(basis, 2, 0).reshape(n, 16, 3))
    tool = tuple(model.tool.tolist()) if np.any(model.tool != 0.0) else None
    constants = ChainConstants(theta=model.theta.copy(), basis=basis,
                               standard=model.convention == 'standard', tool=tool)

    def forget(ref, key=key):
        if _CONSTANTS.get(key, (None,))[0] is ref:
            del _CONSTANTS[key]

    _CONSTANTS[key] = (weakref.ref(model, forget), constants)
    return constants


def link_transforms(model: ArmModel, q: np.ndarray) -> np.ndarray:
    """Homogeneous link transforms A_i(q_i) of every joint, shape (..., n, 4, 4) (m).

    Standard DH: A_i = Rz(theta_i + q_i) Tz(d_i) Tx(a_i) Rx(alpha_i);
    modified DH: A_i = Rx(alpha_i) Tx(a_i) Rz(theta_i + q_i) Tz(d_i) with the row's a, alpha
    being a_{i-1}, alpha_{i-1}.
    """
    theta = np.asarray(q, dtype=float) + model.theta
    rows = _link_entries(model, np.cos(theta), np.sin(theta))
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def frame_chain(model: ArmModel, q: np.ndarray, *, last_rotation: bool = True,
                out: np.ndarray | None = None) -> np.ndarray:
    """Frames T_0..T_n of B configurations with the batch last, shape (n + 1, 3, 4, B).

    ``T[i, :, :3, b]`` is the rotation and ``T[i, :, 3, b]`` the origin (m) of frame i of
    configuration b; T_0 is the base frame.

    :param q: joint angles, shape (B, n), rad.
    :param last_rotation: compute the rotation of frame n too; without it, and if the model
        has no tool offset, only the origin of frame n is computed.
    :param out: array of shape (n + 1, 3, 4, B) to write the frames to (default: a new one).
    """
    constants = chain_constants(model)
    batch, n = q.shape
    trig = workspace('trig', (n, 3, batch))
    theta = q.T + constants.theta[:, None]
    np.cos(theta, out=trig[:, 0])
    np.sin(theta, out=trig[:, 1])
    trig[:, 2] = 1.0
    # Each entry has one non-zero term, so this product is exact whatever the summation.
    links = np.matmul(constants.basis, trig, out=workspace('links', (n, 16, batch)))
    links = links.reshape(n, 4, 4, batch)
    frames = np.empty((n + 1, 3, 4, batch)) if out is None else out
    frames[0] = 0.0
    frames[0, 0, 0] = frames[0, 1, 1] = frames[0, 2, 2] = 1.0
    frames[1] = links[0, :3]
    origin_only = not last_rotation and constants.tool is None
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
    """Return joint axes, joint origins and end-effector point from :func:`frame_chain`.

    :return: z_i and o_i, shape (n, 3, B) each, and p_e, shape (3, B) (m).
    """
    constants = chain_constants(model)
    joints = frames[:-1] if constants.standard else frames[1:]
    return joints[:, :, 2], joints[:, :, 3], _end_effector(constants, frames[-1])


def joint_frames(model: ArmModel, q: np.ndarray) -> JointFrames:
    """Compose the DH transforms of ``model`` at joint angles ``q`` (shape (..., n), rad)."""
    q = np.asarray(q, dtype=float)
    shape, n = q.shape[:-1], q.shape[-1]
    frames = frame_chain(model, q.reshape(-1, n))
    axes, origins, end = chain_axes(model, frames)

    def batch_first(values, tail):
        return np.ascontiguousarray(np.moveaxis(values, -1, 0)).reshape(shape + tail)

    return JointFrames(axes=batch_first(axes, (n, 3)), origins=batch_first(origins, (n, 3)),
                       end_effector=batch_first(end, (3,)),
                       rotation=batch_first(frames[-1, :, :3], (3, 3)))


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
