"""Compiled per-triangle arithmetic shared by the engine's kernels."""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, nogil=True)
def triangle_normal(p: np.ndarray, a: int, b: int, c: int) -> tuple[float, float, float]:
    """``(b - a) × (c - a)`` of the triangle on rows ``a, b, c`` of ``p`` (not
    normalised: its length is twice the area)."""
    e10 = p[b, 0] - p[a, 0]
    e11 = p[b, 1] - p[a, 1]
    e12 = p[b, 2] - p[a, 2]
    e20 = p[c, 0] - p[a, 0]
    e21 = p[c, 1] - p[a, 1]
    e22 = p[c, 2] - p[a, 2]
    return e11 * e22 - e12 * e21, e12 * e20 - e10 * e22, e10 * e21 - e11 * e20
