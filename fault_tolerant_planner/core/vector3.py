"""Small 3-vector helpers on the last axis, cheaper than :func:`numpy.cross` on tiny batches."""

import numpy as np

_NEXT = [1, 2, 0]
_PREV = [2, 0, 1]


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product a x b over the last axis (length 3), broadcasting the others."""
    return a[..., _NEXT] * b[..., _PREV] - a[..., _PREV] * b[..., _NEXT]


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot product over the last axis."""
    return (a * b).sum(axis=-1)
