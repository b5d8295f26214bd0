"""Point-in-mesh queries by ray parity (+x rays), over a (y, z) grid of triangles that is
built once per source. Ties on edges are broken by a symbolic perturbation of the query
point, so a ray through a shared edge is counted once."""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray

from cleave.engine.source.surface import Source
from cleave_geometry._triangle_kernel import triangle_normal

FloatArray = NDArray[np.float64]


@nb.njit(cache=True, inline="always")
def _orient(ay: float, az: float, by: float, bz: float, qy: float, qz: float) -> float:
    o = (by - ay) * (qz - az) - (bz - az) * (qy - ay)
    if o != 0.0:
        return o
    # q perturbed by (+e, +e^2)
    if bz != az:
        return -(bz - az)
    return by - ay


@nb.njit(cache=True)
def _count(
    p: np.ndarray,
    tris: np.ndarray,
    starts: np.ndarray,
    items: np.ndarray,
    origin: np.ndarray,
    cell: np.ndarray,
    dims: np.ndarray,
    q: np.ndarray,
) -> np.ndarray:
    out = np.zeros(q.shape[0], dtype=np.bool_)
    for i in range(q.shape[0]):
        qx, qy, qz = q[i, 0], q[i, 1], q[i, 2]
        gy = int(np.floor((qy - origin[0]) / cell[0]))
        gz = int(np.floor((qz - origin[1]) / cell[1]))
        if gy < 0 or gz < 0 or gy >= dims[0] or gz >= dims[1]:
            continue
        b = gy * dims[1] + gz
        parity = False
        for j in range(starts[b], starts[b + 1]):
            t = items[j]
            a0, a1, a2 = tris[t, 0], tris[t, 1], tris[t, 2]
            o1 = _orient(p[a0, 1], p[a0, 2], p[a1, 1], p[a1, 2], qy, qz)
            o2 = _orient(p[a1, 1], p[a1, 2], p[a2, 1], p[a2, 2], qy, qz)
            o3 = _orient(p[a2, 1], p[a2, 2], p[a0, 1], p[a0, 2], qy, qz)
            if not ((o1 > 0 and o2 > 0 and o3 > 0) or (o1 < 0 and o2 < 0 and o3 < 0)):
                continue
            # x of the triangle's plane at (qy, qz)
            nx, ny, nz = triangle_normal(p, a0, a1, a2)
            if nx == 0.0:
                continue
            x = p[a0, 0] - (ny * (qy - p[a0, 1]) + nz * (qz - p[a0, 2])) / nx
            if x > qx:
                parity = not parity
        out[i] = parity
    return out


def _grid(
    source: Source,
) -> tuple[NDArray[np.int64], NDArray[np.int64], FloatArray, FloatArray, NDArray[np.int64]]:
    cached = source._cache.get("yz_grid")
    if cached is not None:
        return cached  # type: ignore[no-any-return]
    out = _yz_grid(source.surface.positions, np.asarray(source.surface.triangles, dtype=np.int64))
    source._cache["yz_grid"] = out
    return out


def _yz_grid(
    p: FloatArray, tris: NDArray[np.int64]
) -> tuple[NDArray[np.int64], NDArray[np.int64], FloatArray, FloatArray, NDArray[np.int64]]:
    """A (y, z) grid of the triangles' boxes: CSR ``(starts, items)``, origin, cell, dims."""
    lo, ext = _yz_frame(p)
    g = int(max(1, min(1024, np.sqrt(len(tris) / 2.0))))
    dims = np.array([g, g], dtype=np.int64)
    cell = ext / dims
    starts, items = _bin_triangles(
        np.ascontiguousarray(p, dtype=np.float64),
        np.ascontiguousarray(tris, dtype=np.int64),
        lo.astype(np.float64),
        cell.astype(np.float64),
        g,
    )
    return starts, items, lo.astype(np.float64), cell.astype(np.float64), dims


def _yz_frame(p: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The (y, z) box the grid covers: its low corner and extent (never zero)."""
    lo, hi = p[:, 1:].min(axis=0), p[:, 1:].max(axis=0)
    return lo, np.maximum(hi - lo, 1e-12 * max(float(np.max(hi - lo)), 1e-300))


@nb.njit(cache=True, nogil=True)
def _cell_span(
    p: np.ndarray, tris: np.ndarray, t: int, axis: int, lo: float, cell: float, g: int
) -> tuple[int, int]:
    """The first and last grid row the triangle's box covers along ``axis`` (y or z)."""
    a, b, c = p[tris[t, 0], axis], p[tris[t, 1], axis], p[tris[t, 2], axis]
    first = min(max(np.floor((min(a, b, c) - lo) / cell), 0.0), g - 1.0)
    last = min(max(np.floor((max(a, b, c) - lo) / cell), 0.0), g - 1.0)
    return int(first), int(last)


@nb.njit(cache=True, nogil=True)
def _bin_triangles(
    p: np.ndarray, tris: np.ndarray, lo: np.ndarray, cell: np.ndarray, g: int
) -> tuple[np.ndarray, np.ndarray]:
    """Every triangle listed in each ``g × g`` cell its (y, z) box covers: CSR
    ``(starts, items)``, each cell's triangles in index order (a counting sort)."""
    n = tris.shape[0]
    span = np.empty((n, 4), dtype=np.int64)
    starts = np.zeros(g * g + 1, dtype=np.int64)
    for t in range(n):
        y0, y1 = _cell_span(p, tris, t, 1, lo[0], cell[0], g)
        z0, z1 = _cell_span(p, tris, t, 2, lo[1], cell[1], g)
        span[t, 0], span[t, 1], span[t, 2], span[t, 3] = y0, y1, z0, z1
        for cy in range(y0, y1 + 1):
            for cz in range(z0, z1 + 1):
                starts[cy * g + cz + 1] += 1
    for k in range(g * g):
        starts[k + 1] += starts[k]
    fill = starts[:-1].copy()
    items = np.empty(starts[g * g], dtype=np.int64)
    for t in range(n):
        for cy in range(span[t, 0], span[t, 1] + 1):
            for cz in range(span[t, 2], span[t, 3] + 1):
                items[fill[cy * g + cz]] = t
                fill[cy * g + cz] += 1
    return starts, items


def inside_mesh(source: Source, points: FloatArray) -> NDArray[np.bool_]:
    """Whether each point (n, 3) lies inside the source's closed surface."""
    starts, items, origin, cell, dims = _grid(source)
    p = np.ascontiguousarray(source.surface.positions, dtype=np.float64)
    tris = np.ascontiguousarray(source.surface.triangles, dtype=np.int64)
    q = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    return np.asarray(_count(p, tris, starts, items, origin, cell, dims, q))


def inside_surface(
    positions: FloatArray, triangles: NDArray[np.integer], points: FloatArray
) -> NDArray[np.bool_]:
    """Whether each point (n, 3) lies inside the closed surface ``positions, triangles``."""
    p = np.ascontiguousarray(positions, dtype=np.float64)
    tris = np.ascontiguousarray(triangles, dtype=np.int64)
    q = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    if len(tris) == 0 or len(q) == 0:
        return np.zeros(len(q), dtype=bool)
    few = len(q) <= _DIRECT_POINTS
    starts, items, origin, cell, dims = _one_cell(p, tris) if few else _yz_grid(p, tris)
    return np.asarray(_count(p, tris, starts, items, origin, cell, dims, q))


#: Up to this many points a query tests every triangle (a grid of one cell): building
#: the grid (~0.1 µs a triangle) would cost more than it saves.
_DIRECT_POINTS = 16


def _one_cell(
    p: FloatArray, tris: NDArray[np.int64]
) -> tuple[NDArray[np.int64], NDArray[np.int64], FloatArray, FloatArray, NDArray[np.int64]]:
    """:func:`_yz_grid` with one cell (every triangle in it), the same origin and
    extent: a ray crosses the same triangles, a point outside the box none."""
    lo, ext = _yz_frame(p)
    starts = np.array([0, len(tris)], dtype=np.int64)
    items = np.arange(len(tris), dtype=np.int64)
    return starts, items, lo.astype(np.float64), ext.astype(np.float64), np.ones(2, dtype=np.int64)
