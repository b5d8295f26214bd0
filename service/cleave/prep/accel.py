"""A uniform grid of triangle bounding boxes, as flat arrays (CSR), for local queries.

The grid covers the mesh bounds with ``dims`` cells of size ``cell`` (about twice the
typical triangle size, so a triangle lies in a few cells). Cell ``(i, j, k)`` has flat
index ``(i * dims[1] + j) * dims[2] + k`` and lists, in ascending order, every triangle
whose axis-aligned bounding box overlaps it: ``items[starts[c] : starts[c + 1]]``. A box
query therefore touches only the triangles near it (a superset of those intersecting
the box; exact tests are the caller's).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

#: Cell edge as a multiple of the typical triangle size (sqrt of twice the mean area).
CELL_SCALE = 2.0
MAX_CELLS = 1 << 20
#: Most (cell, triangle) entries a grid may hold (~130 MB per int64 array while built).
MAX_ENTRIES = 1 << 24


@dataclass(frozen=True, eq=False)
class TriangleGrid:
    """Uniform grid over triangle AABBs: ``origin`` (3,), ``cell`` (3,), ``dims`` (3,),
    ``starts`` (C + 1,) int64 and ``items`` int32 (triangle indices per cell)."""

    origin: NDArray[np.float64]
    cell: NDArray[np.float64]
    dims: NDArray[np.int64]
    starts: NDArray[np.int64]
    items: NDArray[np.int32]

    def cells_of_box(self, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> NDArray[np.int64]:
        """Flat indices of the grid cells overlapping the box ``[lo, hi]``."""
        a = np.clip(np.floor((np.asarray(lo) - self.origin) / self.cell), 0, self.dims - 1)
        b = np.clip(np.floor((np.asarray(hi) - self.origin) / self.cell), 0, self.dims - 1)
        a, b = a.astype(np.int64), b.astype(np.int64)
        if np.any(np.asarray(hi) < self.origin) or np.any(
            np.asarray(lo) > self.origin + self.cell * self.dims
        ):
            return np.zeros(0, np.int64)
        i, j, k = np.meshgrid(
            np.arange(a[0], b[0] + 1),
            np.arange(a[1], b[1] + 1),
            np.arange(a[2], b[2] + 1),
            indexing="ij",
        )
        flat = (i * self.dims[1] + j) * self.dims[2] + k
        return np.asarray(flat.reshape(-1), dtype=np.int64)

    def query_box(self, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> NDArray[np.int32]:
        """Sorted unique triangles whose AABB may overlap the box ``[lo, hi]``."""
        cells = self.cells_of_box(lo, hi)
        if len(cells) == 0:
            return np.zeros(0, np.int32)
        chunks = [self.items[self.starts[c] : self.starts[c + 1]] for c in cells]
        return np.unique(np.concatenate(chunks)) if chunks else np.zeros(0, np.int32)


def grid_dims(corners: NDArray[np.float64], size: NDArray[np.float64]) -> NDArray[np.int64]:
    """Cells per axis for triangles ``corners`` (T, 3, 3) within a box of ``size`` (3,):
    cells about :data:`CELL_SCALE` times the typical triangle size, at most 1024 per
    axis and :data:`MAX_CELLS` in all.

    Computed in units of the box's largest side, so the cap holds at any scale: products
    of tiny or huge lengths (areas, volumes) neither underflow to zero nor overflow.
    """
    side = float(np.max(size)) if size.size else 0.0
    if not (math.isfinite(side) and side > 0.0):
        return np.ones(3, np.int64)
    unit = np.maximum(np.asarray(size, np.float64) / side, 1e-3)  # each in [1e-3, 1]
    q = np.asarray(corners, np.float64) / side
    area = float(np.linalg.norm(np.cross(q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]), axis=1).sum()) / 2
    typical = CELL_SCALE * math.sqrt(2.0 * area / max(len(q), 1)) if math.isfinite(area) else 1.0
    floor = (float(np.prod(unit)) / MAX_CELLS) ** (1.0 / 3.0)  # prod(unit) >= 1e-9
    dims = np.clip(np.ceil(unit / max(typical, floor)), 1, 1024).astype(np.int64)
    while int(np.prod(dims)) > MAX_CELLS:  # rounding up may overshoot the cap a little
        dims = np.maximum(dims - (dims == dims.max()), 1)
    return np.asarray(dims, dtype=np.int64)


def build_grid(positions: NDArray[np.float64], triangles: NDArray[np.integer]) -> TriangleGrid:
    """Bin every triangle's AABB into a uniform grid of cells about twice the typical
    triangle size (at most 2^20 cells, 1024 per axis, and :data:`MAX_ENTRIES` entries:
    a grid that would hold more is coarsened before it is allocated)."""
    p = positions[np.asarray(triangles)]
    tlo, thi = p.min(axis=1), p.max(axis=1)
    lo, hi = positions.min(axis=0), positions.max(axis=0)
    dims = grid_dims(p - lo, hi - lo)
    extent = np.maximum(hi - lo, 1e-3 * max(float(np.max(hi - lo)), 1e-300))
    while True:
        cell = extent / dims
        a = np.clip(np.floor((tlo - lo) / cell), 0, dims - 1).astype(np.int64)
        b = np.clip(np.floor((thi - lo) / cell), 0, dims - 1).astype(np.int64)
        span = b - a + 1
        counts = np.prod(span, axis=1)
        # The entries are counted before they are made: large triangles over a fine grid
        # (a few big faces among many tiny ones) coarsen it instead of exhausting memory.
        if int(counts.sum()) <= max(MAX_ENTRIES, len(triangles)) or int(dims.max()) == 1:
            break
        dims = np.maximum(dims // 2, 1)
    tri = np.repeat(np.arange(len(triangles), dtype=np.int64), counts)
    local = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    sy, sz = span[tri, 1], span[tri, 2]
    ci = a[tri, 0] + local // (sy * sz)
    cj = a[tri, 1] + (local // sz) % sy
    ck = a[tri, 2] + local % sz
    flat = (ci * dims[1] + cj) * dims[2] + ck
    order = np.lexsort((tri, flat))
    total = int(np.prod(dims))
    starts = np.zeros(total + 1, np.int64)
    np.cumsum(np.bincount(flat, minlength=total), out=starts[1:])
    return TriangleGrid(
        origin=lo.astype(np.float64),
        cell=cell.astype(np.float64),
        dims=dims,
        starts=starts,
        items=tri[order].astype(np.int32),
    )
