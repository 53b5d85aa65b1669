"""
The general revolute link A_i = B_i Rot(k_i, theta_i + q_i) F_i and its forms.

B_i and F_i are constant 4 x 4 rigid transforms (translation in m), k_i the unit joint axis
and theta_i a constant offset (rad). DH rows are special cases (:func:`dh_link_table`). For
the kinematics every chain is brought to one of two layouts in which joint i turns about the
z axis of a frame of the chain, through that frame's origin:

* ``standard`` DH: k_i = z and B_i = I, so joint i turns about z_{i-1} of frame i-1;
* every other chain, "z-aligned" (:func:`align_links`): k_i = z and F_i = I, so
  A_i = B_i Rz(theta_i + q_i) and joint i turns about z_i of frame i (modified DH rows
  already have this form, with F_i = Tz(d_i) sliding along that axis).

Aligning uses Rot(k, t) = Q Rz(t) Q^T for any rotation Q with Q z = k: the link becomes
(G_{i-1} B_i Q_i) Rz(theta_i + q_i) with G_i = Q_i^T F_i (G_0 = I), and G_n is what is left
after the last joint, returned as the end-effector offset (a point and a rotation).
"""

from dataclasses import dataclass

from fault_tolerant_planner.core.errors import ConfigError
import numpy as np

Z = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class LinkTable:
    """
    The constant parts of the link transforms A_i = B_i Rot(k_i, theta_i + q_i) F_i.

    :ivar before: B_i, shape (n, 4, 4) (translation in m).
    :ivar axes: unit joint axes k_i in the frame after B_i, shape (n, 3).
    :ivar after: F_i, shape (n, 4, 4) (translation in m).
    """

    before: np.ndarray
    axes: np.ndarray
    after: np.ndarray

    def __post_init__(self) -> None:
        """Check shapes, that the transforms are rigid and the axes unit; freeze the arrays."""
        before = np.array(self.before, dtype=float)
        after = np.array(self.after, dtype=float)
        axes = np.array(self.axes, dtype=float)
        n = len(axes)
        if before.shape != (n, 4, 4) or after.shape != (n, 4, 4) or axes.shape != (n, 3):
            raise ConfigError('links', f'need (n, 4, 4), (n, 3), (n, 4, 4) arrays, got '
                              f'{before.shape}, {axes.shape}, {after.shape}')
        for name, value in (('before', before), ('after', after), ('axes', axes)):
            if not np.all(np.isfinite(value)):
                raise ConfigError(f'links.{name}', 'must be finite')
        for name, value in (('before', before), ('after', after)):
            if not _rigid(value):
                raise ConfigError(f'links.{name}', 'must be rigid transforms')
        if np.any(np.abs(np.linalg.norm(axes, axis=-1) - 1.0) > 1e-12):
            raise ConfigError('links.axes', 'must be unit vectors')
        for name, value in (('before', before), ('axes', axes), ('after', after)):
            value.flags.writeable = False
            object.__setattr__(self, name, value)

    @property
    def z_aligned(self) -> bool:
        """Whether every k_i is z and every F_i the identity (the aligned layout)."""
        return bool(np.all(self.axes == Z) and np.all(self.after == np.eye(4)))


def _rigid(transforms: np.ndarray) -> bool:
    rotation = transforms[:, :3, :3]
    gram = np.einsum('nji,njk->nik', rotation, rotation)
    return bool(np.abs(gram - np.eye(3)).max(initial=0.0) <= 1e-9
                and np.all(np.linalg.det(rotation) > 0)
                and np.all(transforms[:, 3] == [0.0, 0.0, 0.0, 1.0]))


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """Homogeneous rotation by ``angle`` (rad) about the unit ``axis`` (Rodrigues), (4, 4)."""
    x, y, z = axis
    skew = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    matrix = np.eye(4)
    matrix[:3, :3] = np.eye(3) + np.sin(angle) * skew + (1.0 - np.cos(angle)) * skew @ skew
    return matrix


def z_to_axis(axis: np.ndarray) -> np.ndarray:
    """
    Return a rotation Q (4 x 4) with Q z = ``axis`` (unit, shape (3,)).

    Exactly the identity for z and a half turn about x for -z; otherwise the shortest turn.
    """
    if np.array_equal(axis, Z):
        return np.eye(4)
    if np.array_equal(axis, -Z):
        return np.diag([1.0, -1.0, -1.0, 1.0])
    normal = np.cross(Z, axis)
    size = np.linalg.norm(normal)
    return rotation_about(normal / size, float(np.arctan2(size, axis[2])))


def align_links(table: LinkTable, tool: np.ndarray, tip_rotation: np.ndarray
                ) -> tuple[LinkTable, np.ndarray, np.ndarray]:
    """
    Bring ``table`` to the z-aligned layout (see the module docstring).

    :param tool: end-effector point in the frame after F_n, shape (3,), m.
    :param tip_rotation: end-effector orientation in that frame, shape (3, 3).
    :return: the aligned table, and the end-effector point (m) and orientation in the last
        aligned frame. An aligned table comes back unchanged.
    """
    n = len(table.axes)
    before = np.empty((n, 4, 4))
    carried = np.eye(4)                              # G_{i-1}
    for i in range(n):
        turn = z_to_axis(table.axes[i])
        before[i] = carried @ table.before[i] @ turn
        carried = turn.T @ table.after[i]
    aligned = LinkTable(before=before, axes=np.tile(Z, (n, 1)),
                        after=np.broadcast_to(np.eye(4), (n, 4, 4)))
    return aligned, carried[:3, 3] + carried[:3, :3] @ tool, carried[:3, :3] @ tip_rotation


def _rot_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0, 0.0], [0.0, c, -s, 0.0], [0.0, s, c, 0.0],
                     [0.0, 0.0, 0.0, 1.0]])


def _shift(x: float, y: float, z: float) -> np.ndarray:
    matrix = np.eye(4)
    matrix[:3, 3] = x, y, z
    return matrix


def dh_link_table(standard: bool, d: np.ndarray, a: np.ndarray, alpha: np.ndarray
                  ) -> LinkTable:
    """
    Return the :class:`LinkTable` of a DH table (theta_i stays the model's offset).

    Standard: B_i = I, k_i = z, F_i = Tz(d_i) Tx(a_i) Rx(alpha_i); modified:
    B_i = Rx(alpha_{i-1}) Tx(a_{i-1}), k_i = z, F_i = Tz(d_i).

    :param standard: standard DH (``arm_model.Convention.STANDARD``); False: modified DH
        (this module sits below :mod:`arm_model` and does not import it).
    :param d: d_i, shape (n,), m.  :param a: a_i (modified: a_{i-1}), shape (n,), m.
    :param alpha: alpha_i (modified: alpha_{i-1}), shape (n,), rad.
    :return: the link form of the table.
    """
    n = len(d)
    axes = np.tile(Z, (n, 1))
    if standard:
        after = np.array([_shift(0.0, 0.0, d[i]) @ _shift(a[i], 0.0, 0.0) @ _rot_x(alpha[i])
                          for i in range(n)])
        return LinkTable(before=np.broadcast_to(np.eye(4), (n, 4, 4)), axes=axes, after=after)
    before = np.array([_rot_x(alpha[i]) @ _shift(a[i], 0.0, 0.0) for i in range(n)])
    after = np.array([_shift(0.0, 0.0, d[i]) for i in range(n)])
    return LinkTable(before=before, axes=axes, after=after)


def link_basis(table: LinkTable) -> np.ndarray:
    """
    Return constant matrices (C_i, S_i, K_i) with A_i = C_i cos + S_i sin + K_i, (n, 4, 4, 3).

    From Rot(k, t) = (I - k k^T) cos t + [k]x sin t + k k^T (1 in the homogeneous corner):
    C_i = B_i (I - k k^T) F_i, S_i = B_i [k]x F_i, K_i = B_i (k k^T + e_4 e_4^T) F_i. For DH
    rows every entry has at most one of the three non-zero, and the products are exact.
    """
    k = table.axes
    n = len(k)
    outer = k[:, :, None] * k[:, None, :]
    rotation = np.zeros((3, n, 4, 4))
    rotation[0, :, :3, :3] = np.eye(3) - outer
    rotation[1, :, :3, :3] = [[[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]] for x, y, z in k]
    rotation[2, :, :3, :3] = outer
    rotation[2, :, 3, 3] = 1.0
    return np.moveaxis(table.before @ rotation @ table.after, 0, -1)
