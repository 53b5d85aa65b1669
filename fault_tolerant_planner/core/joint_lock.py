"""Locked-joint sets: healthy-joint masks, reduced Jacobians (eq. 2) and zero padding (eq. 13)."""

from collections.abc import Iterable

import numpy as np


def healthy_mask(n_joints: int, locked: Iterable[int] = ()) -> np.ndarray:
    """
    Boolean mask of the healthy joints, shape (n,).

    :param n_joints: number of joints n.
    :param locked: indices (0-based) of the locked joints.
    :raises ValueError: an index is out of range.
    """
    mask = np.ones(n_joints, dtype=bool)
    for k in locked:
        if not 0 <= int(k) < n_joints:
            raise ValueError(f'locked joint index {k} out of range 0..{n_joints - 1}')
        mask[int(k)] = False
    return mask


def reduced_jacobian(jacobian: np.ndarray, locked: Iterable[int]) -> np.ndarray:
    """
    Reduced Jacobian ^kJ of eq. (2): the columns of the locked joints removed.

    :param jacobian: shape (..., r, n).
    :param locked: indices of the locked joints.
    :return: shape (..., r, n - len(locked)), same unit as ``jacobian``.
    """
    return jacobian[..., healthy_mask(jacobian.shape[-1], locked)]


def pad_locked(reduced: np.ndarray, healthy: np.ndarray) -> np.ndarray:
    """
    Zero-pad a vector over the healthy joints back to all n joints (eq. 13).

    :param reduced: shape (..., m) with m = healthy.sum().
    :param healthy: healthy-joint mask, shape (n,).
    :return: shape (..., n), zero at the locked joints.
    """
    padded = np.zeros(reduced.shape[:-1] + healthy.shape, dtype=reduced.dtype)
    padded[..., healthy] = reduced
    return padded
