"""Generated UVs of interior faces: a planar projection per face plane (NVIDIA Blast style)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def plane_basis(normals: FloatArray) -> tuple[FloatArray, FloatArray]:
    """A deterministic orthonormal tangent pair (u, v) for every unit normal (n, 3)."""
    n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    axis = np.zeros_like(n)
    axis[np.arange(len(n)), np.argmin(np.abs(n), axis=1)] = 1.0
    u = _cross(n, axis)
    u /= np.maximum(np.sqrt(np.einsum("ij,ij->i", u, u)), 1e-300)[:, None]
    v = _cross(n, u)
    return u, v


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise cross product of (n, 3) arrays (cheaper than ``np.cross``)."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def planar_uvs(points: FloatArray, normals: FloatArray, scale: float) -> FloatArray:
    """UVs of ``points`` (n, 3) projected on the planes of ``normals`` (n, 3), ``scale``
    mesh units per UV unit."""
    u, v = plane_basis(normals)
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    return np.column_stack([np.einsum("ij,ij->i", p, u), np.einsum("ij,ij->i", p, v)]) / scale
