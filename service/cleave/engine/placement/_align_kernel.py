"""Numba kernel of the alignment: point-to-triangle distances (Ericson's closest-point
regions), the filter that finds the triangles nearest an impact point."""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, nogil=True)
def _dot(u: np.ndarray, v: np.ndarray) -> float:
    return float(u[0] * v[0] + u[1] * v[1] + u[2] * v[2])


@nb.njit(cache=True, nogil=True)
def _distance(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    """Distance from ``p`` to the triangle ``a, b, c``."""
    ab, ac, ap, bp, cp = b - a, c - a, p - a, p - b, p - c
    d1, d2, d3, d4, d5, d6 = (
        _dot(ab, ap),
        _dot(ac, ap),
        _dot(ab, bp),
        _dot(ac, bp),
        _dot(ab, cp),
        _dot(ac, cp),
    )
    if d1 <= 0 and d2 <= 0:
        return float(np.sqrt(_dot(ap, ap)))
    if d3 >= 0 and d4 <= d3:
        return float(np.sqrt(_dot(bp, bp)))
    if d6 >= 0 and d5 <= d6:
        return float(np.sqrt(_dot(cp, cp)))
    vc = d1 * d4 - d3 * d2
    vb = d5 * d2 - d1 * d6
    va = d3 * d6 - d5 * d4
    if vc <= 0 and d1 >= 0 and d3 <= 0:
        q = a + d1 / (d1 - d3) * ab
    elif vb <= 0 and d2 >= 0 and d6 <= 0:
        q = a + d2 / (d2 - d6) * ac
    elif va <= 0 and (d4 - d3) >= 0 and (d5 - d6) >= 0:
        q = b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b)
    else:
        denom = 1.0 / (va + vb + vc)
        q = a + ab * (vb * denom) + ac * (vc * denom)
    e = p - q
    return float(np.sqrt(_dot(e, e)))


@nb.njit(cache=True, nogil=True)
def triangle_distances(p: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Distance from ``p`` to each triangle of ``corners`` ``(n, 3, 3)``."""
    out = np.empty(corners.shape[0])
    for t in range(corners.shape[0]):
        out[t] = _distance(p, corners[t, 0], corners[t, 1], corners[t, 2])
    return out


@nb.njit(cache=True, nogil=True)
def squared_distances(points: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``|points[i] - p|²`` per row, bit for bit what ``einsum("ij,ij->i")`` gives for
    the rows of ``points - p`` (numpy 2 sums a row of three as ``(x² + z²) + y²``)."""
    out = np.empty(points.shape[0])
    for i in range(points.shape[0]):
        dx, dy, dz = points[i, 0] - p[0], points[i, 1] - p[1], points[i, 2] - p[2]
        out[i] = (dx * dx + dz * dz) + dy * dy
    return out
