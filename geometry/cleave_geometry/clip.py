"""Convex polytopes clipped by half-spaces (a compiled clipper; see ``_clip_kernel``)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from cleave_geometry import _clip_kernel


def clip_buffers() -> tuple[Any, Any, Any]:
    """Scratch buffers of the clip kernel: two polytopes and the work arrays (sizes
    given: a compiled function called with its defaults omitted pays for a slow dispatch,
    ~40 µs)."""
    return (
        _clip_kernel.poly_buffers(512, 256),
        _clip_kernel.poly_buffers(512, 256),
        _clip_kernel.work_buffers(512),
    )


def clip_box(
    lo: NDArray[np.float64], hi: NDArray[np.float64], planes: NDArray[np.float64], eps: float
) -> tuple[NDArray[np.float64], NDArray[np.int32], float]:
    """The box ``[lo, hi]`` clipped by ``planes`` (rows ``(n, d)``: ``n · x <= d`` kept):
    ``(vertices, outward triangles, volume)`` (empty arrays when nothing is left)."""
    P, Q, W = clip_buffers()
    lo = np.ascontiguousarray(lo, dtype=np.float64)
    hi = np.ascontiguousarray(hi, dtype=np.float64)
    nv, nf = _clip_kernel.box_into(P, lo, hi)
    rows = np.ascontiguousarray(planes, dtype=np.float64).reshape(-1, 4)
    status, nv, nf = _clip_kernel.clip_all(P, nv, nf, Q, W, rows, float(eps))
    if status == _clip_kernel.EMPTY or nv == 0:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int32), 0.0
    verts, tris = _clip_kernel.triangulate(P, nv, nf)
    return verts, tris, float(_clip_kernel.volume(P, nv, nf))
