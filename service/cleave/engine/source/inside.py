"""Point-in-mesh queries by ray parity (+x rays), over a (y, z) grid of triangles that is
built once per source. Ties on edges are broken by a symbolic perturbation of the query
point, so a ray through a shared edge is counted once."""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray

from cleave.engine.source.surface import Source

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
            e1x = p[a1, 0] - p[a0, 0]
            e1y = p[a1, 1] - p[a0, 1]
            e1z = p[a1, 2] - p[a0, 2]
            e2x = p[a2, 0] - p[a0, 0]
            e2y = p[a2, 1] - p[a0, 1]
            e2z = p[a2, 2] - p[a0, 2]
            nx = e1y * e2z - e1z * e2y
            ny = e1z * e2x - e1x * e2z
            nz = e1x * e2y - e1y * e2x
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
    c = p[tris][:, :, 1:]
    tlo, thi = c.min(axis=1), c.max(axis=1)
    lo, hi = p[:, 1:].min(axis=0), p[:, 1:].max(axis=0)
    ext = np.maximum(hi - lo, 1e-12 * max(float(np.max(hi - lo)), 1e-300))
    g = int(max(1, min(1024, np.sqrt(len(tris) / 2.0))))
    dims = np.array([g, g], dtype=np.int64)
    cell = ext / dims
    a = np.clip(np.floor((tlo - lo) / cell), 0, dims - 1).astype(np.int64)
    b = np.clip(np.floor((thi - lo) / cell), 0, dims - 1).astype(np.int64)
    span = b - a + 1
    counts = span[:, 0] * span[:, 1]
    tri = np.repeat(np.arange(len(tris), dtype=np.int64), counts)
    local = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    cy = a[tri, 0] + local // span[tri, 1]
    cz = a[tri, 1] + local % span[tri, 1]
    flat = cy * dims[1] + cz
    order = np.argsort(flat, kind="stable")
    items = tri[order]
    starts = np.searchsorted(flat[order], np.arange(g * g + 1)).astype(np.int64)
    return starts, items, lo.astype(np.float64), cell.astype(np.float64), dims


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
    few = len(tris) * len(q) <= _DIRECT_WORK
    starts, items, origin, cell, dims = _one_cell(p, tris) if few else _yz_grid(p, tris)
    return np.asarray(_count(p, tris, starts, items, origin, cell, dims, q))


#: Below this many (triangle, point) pairs a query tests every triangle (a grid of one
#: cell): building the grid would cost more than it saves.
_DIRECT_WORK = 500_000


def _one_cell(
    p: FloatArray, tris: NDArray[np.int64]
) -> tuple[NDArray[np.int64], NDArray[np.int64], FloatArray, FloatArray, NDArray[np.int64]]:
    """:func:`_yz_grid` with one cell (every triangle in it), the same origin and
    extent: a ray crosses the same triangles, a point outside the box none."""
    lo, hi = p[:, 1:].min(axis=0), p[:, 1:].max(axis=0)
    ext = np.maximum(hi - lo, 1e-12 * max(float(np.max(hi - lo)), 1e-300))
    starts = np.array([0, len(tris)], dtype=np.int64)
    items = np.arange(len(tris), dtype=np.int64)
    return starts, items, lo.astype(np.float64), ext.astype(np.float64), np.ones(2, dtype=np.int64)
