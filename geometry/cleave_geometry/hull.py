"""Convex hulls of 3-D point sets (a compiled quickhull)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cleave_geometry import _hull_kernel

#: :func:`convex_hull` outcomes: a hull, points spanning no volume, or a failure of the
#: compiled kernel (degenerate input: use another hull).
HULL_OK = _hull_kernel.OK
HULL_FLAT = _hull_kernel.FLAT
HULL_FAILED = _hull_kernel.FAILED


def convex_hull(
    points: NDArray[np.float64], eps: float
) -> tuple[int, NDArray[np.int64], NDArray[np.int64]]:
    """``(status, vertex indices, triangles)`` of the convex hull of ``points`` (``(n,
    3)``): triangles index ``points``, outward; points within ``eps`` of a face count as
    on it."""
    pts = np.ascontiguousarray(points, dtype=np.float64)
    status, verts, tris = _hull_kernel.convex_hull(pts, float(eps))
    return int(status), verts, tris
