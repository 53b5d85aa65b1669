"""Small 3-vector helpers on the last axis, cheaper than :func:`numpy.cross` on tiny batches."""

import numpy as np

_NEXT = np.array([1, 2, 0])
_PREV = np.array([2, 0, 1])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product a x b over the last axis (length 3), broadcasting the others."""
    a, b = np.asarray(a), np.asarray(b)
    return a.take(_NEXT, axis=-1) * b.take(_PREV, axis=-1) - a.take(
        _PREV, axis=-1) * b.take(_NEXT, axis=-1)


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot product over the last axis."""
    return np.add.reduce(a * b, axis=-1)
