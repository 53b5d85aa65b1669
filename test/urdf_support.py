"""URDF test arms and seeded configurations within their limits."""

from pathlib import Path

from fault_tolerant_planner.core.arm_file import load_arm_model
import numpy as np

DATA = Path(__file__).resolve().parent / 'data'
CONFIG = Path(__file__).resolve().parent.parent / 'config'

# (file, base link, tip link): two real 7-DOF arms and one with odd axes, rpy offsets, fixed
# joints inside the chain and a continuous joint.
URDF_ARMS = {
    'panda': (CONFIG / 'panda_arm.urdf', None, None),
    'iiwa14': (DATA / 'iiwa14.urdf', None, None),
    'odd_chain': (DATA / 'odd_chain.urdf', 'world', 'tool'),
}


def load_test_arm(name: str):
    """Return the :class:`ArmModel` of one of :data:`URDF_ARMS`."""
    path, base, tip = URDF_ARMS[name]
    return load_arm_model(path, base_link=base, tip_link=tip)


def configurations_within_limits(model, count: int, seed: int) -> np.ndarray:
    """Seeded uniform joint angles inside the limits (+-pi without a limit), shape (count, n)."""
    lower = np.where(np.isfinite(model.position_lower), model.position_lower, -np.pi)
    upper = np.where(np.isfinite(model.position_upper), model.position_upper, np.pi)
    return np.random.default_rng(seed).uniform(lower, upper, (count, model.n_joints))
