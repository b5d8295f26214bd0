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
    u = np.cross(n, axis)
    u /= np.maximum(np.linalg.norm(u, axis=1), 1e-300)[:, None]
    v = np.cross(n, u)
    return u, v


def planar_uvs(points: FloatArray, normals: FloatArray, scale: float) -> FloatArray:
    """UVs of ``points`` (n, 3) projected on the planes of ``normals`` (n, 3), ``scale``
    mesh units per UV unit."""
    u, v = plane_basis(normals)
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    return np.column_stack([np.einsum("ij,ij->i", p, u), np.einsum("ij,ij->i", p, v)]) / scale
