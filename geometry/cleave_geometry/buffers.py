"""Growable buffers for the compiled kernels: the one place that doubles an array."""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, nogil=True)
def grow(a: np.ndarray, need: int) -> np.ndarray:
    """``a`` itself if it has ``need`` rows, else a copy with room for at least ``need``
    rows (twice as many, or ``need`` if more) whose first ``len(a)`` rows are ``a``'s.
    Any number of dimensions; the rows are along the first axis."""
    if need <= a.shape[0]:
        return a
    shape = (max(need, 2 * a.shape[0]),) + a.shape[1:]  # noqa: RUF005 (numba: no starred tuples)
    out = np.empty(shape, dtype=a.dtype)
    out[: a.shape[0]] = a
    return out
