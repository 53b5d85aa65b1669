"""
The arm left when joints are locked: the locked joints frozen at their angles, folded away.

With joint k locked at q_k its link A_k(q_k) = B_k Rot(k_k, theta_k + q_k) F_k is a constant
transform, so the chain A_1 ... A_n of :mod:`link_table` is that of an arm with n - 1 joints:
each run of frozen links is multiplied into the F of the healthy joint before it (or into the
B of the first healthy joint). The reduced arm's kinematics, its position Jacobian (the
columns of eq. 2 without the locked ones), w and grad w over the healthy joints, are exactly
those the planner uses on the full arm with the locked set; so a task, a c(t) and a further
lock can be planned on it with every tool made for a healthy arm.
"""

from dataclasses import dataclass

from fault_tolerant_planner.core.arm_model import ArmModel, Convention
from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.core.link_table import LinkTable, rotation_about
import numpy as np


@dataclass(frozen=True)
class ReducedArm:
    """
    An arm with some joints locked, as an arm of its healthy joints.

    :ivar arm: the reduced model (``urdf`` convention), n - len(locked) joints.
    :ivar full: the model it comes from.
    :ivar locked: indices (in ``full``) of the locked joints, sorted.
    :ivar angles: the full arm's joint angles the locked ones are frozen at, shape (n,), rad.
    :ivar healthy: indices (in ``full``) of the joints of ``arm``, in order.
    """

    arm: ArmModel
    full: ArmModel
    locked: tuple[int, ...]
    angles: np.ndarray
    healthy: tuple[int, ...]

    def reduce(self, q: np.ndarray) -> np.ndarray:
        """Return the healthy joints' angles of a full configuration, shape (m,), rad."""
        return np.asarray(q, dtype=float)[list(self.healthy)]

    def expand(self, q_reduced: np.ndarray) -> np.ndarray:
        """Return the full configuration of reduced angles, locked ones frozen, shape (n,)."""
        q = self.angles.copy()
        q[list(self.healthy)] = q_reduced
        return q

    def index(self, full_index: int) -> int:
        """
        Return the reduced arm's index of a healthy joint of the full arm.

        :raises ConfigError: the joint is locked.
        """
        if full_index not in self.healthy:
            raise ConfigError('joint', f'{self.full.joint_names[full_index]} is locked')
        return self.healthy.index(full_index)


def reduced_arm(model: ArmModel, q: np.ndarray, locked: set[int] | tuple[int, ...]
                ) -> ReducedArm:
    """
    Freeze the ``locked`` joints of ``model`` at their angles in ``q`` and fold them away.

    :param q: joint angles of the full arm, shape (n,), rad (the locked ones are used).
    :param locked: indices of the locked joints; empty gives the arm itself.
    :raises ConfigError: an index out of range, or every joint locked.
    """
    n = model.n_joints
    q = np.asarray(q, dtype=float)
    if q.shape != (n,) or not np.all(np.isfinite(q)):
        raise ConfigError('configuration', f'must be {n} finite angles (rad)')
    locked = tuple(sorted({int(k) for k in locked}))
    for k in locked:
        if not 0 <= k < n:
            raise ConfigError('locked', f'joint index {k} out of range 0..{n - 1}')
    healthy = tuple(i for i in range(n) if i not in locked)
    if not healthy:
        raise ConfigError('locked', 'every joint is locked')
    if not locked:
        return ReducedArm(arm=model, full=model, locked=(), angles=q.copy(), healthy=healthy)
    table = model.link_table
    before, after = [], []
    carried = np.eye(4)                 # frozen links since the last healthy joint
    for i in range(n):
        if i in locked:
            frozen = (table.before[i] @ rotation_about(table.axes[i], model.theta[i] + q[i])
                      @ table.after[i])
            if after:
                after[-1] = after[-1] @ frozen
            else:
                carried = carried @ frozen
            continue
        before.append(carried @ table.before[i])
        after.append(np.array(table.after[i]))
        carried = np.eye(4)
    keep = list(healthy)
    names = [model.joint_names[k] for k in locked]
    arm = ArmModel(
        name=f'{model.name} ({", ".join(names)} locked)', convention=Convention.URDF,
        joint_names=tuple(model.joint_names[i] for i in keep),
        theta=model.theta[keep], tool=model.tool, tip_rotation=model.tip_rotation,
        velocity_limit=model.velocity_limit[keep],
        acceleration_limit=model.acceleration_limit[keep],
        position_lower=model.position_lower[keep], position_upper=model.position_upper[keep],
        links=LinkTable(before=np.array(before), axes=table.axes[keep],
                        after=np.array(after)),
        base_link=model.base_link, tip_link=model.tip_link)
    return ReducedArm(arm=arm, full=model, locked=locked, angles=q.copy(), healthy=healthy)
