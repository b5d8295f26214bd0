"""Cheap self-intersection detection: triangle pairs that cross, found through the grid.

Candidates are pairs of triangles listed in the same grid cell, sharing no vertex, with
overlapping bounding boxes; a pair crosses when an edge of one pierces the interior of
the other (Möller–Trumbore, strict, with a small relative tolerance so that touching is
not counted). Pairs sharing a vertex are not tested, so folds at a shared vertex are
missed: this is a cheap screen, not a proof.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from cleave.prep.accel import TriangleGrid, build_grid

#: Skip the test (report it as not checked) above this many candidate pairs.
MAX_PAIRS = 4_000_000
_CHUNK = 250_000


def candidate_pairs(grid: TriangleGrid) -> NDArray[np.int64] | None:
    """Unique (i < j) triangle pairs sharing a grid cell, or ``None`` if there are too many."""
    counts = np.diff(grid.starts)
    if int((counts * (counts - 1) // 2).sum()) > MAX_PAIRS:
        return None
    chunks = []
    for n in np.unique(counts[counts > 1]).tolist():
        cells = np.flatnonzero(counts == n)
        i, j = np.triu_indices(n, k=1)
        base = grid.starts[cells][:, None]
        chunks.append(
            np.stack([grid.items[base + i].ravel(), grid.items[base + j].ravel()], axis=1)
        )
    if not chunks:
        return np.zeros((0, 2), np.int64)
    pairs = np.sort(np.concatenate(chunks).astype(np.int64), axis=1)
    width = int(pairs.max()) + 1
    key = np.sort(pairs[:, 0] * width + pairs[:, 1])
    key = key[np.concatenate([[True], key[1:] != key[:-1]])]
    return np.stack([key // width, key % width], axis=1)


def crossing_pairs(
    positions: NDArray[np.float64],
    triangles: NDArray[np.integer],
    grid: TriangleGrid | None = None,
) -> NDArray[np.int64] | None:
    """Pairs of non-adjacent triangles that cross each other (``None``: too many to test)."""
    tris = np.asarray(triangles, dtype=np.int64)
    if len(tris) < 2:
        return np.zeros((0, 2), np.int64)
    grid = build_grid(positions, tris) if grid is None else grid
    pairs = candidate_pairs(grid)
    if pairs is None:
        return None
    a, b = tris[pairs[:, 0]], tris[pairs[:, 1]]
    shared = (a[:, :, None] == b[:, None, :]).any(axis=(1, 2))
    pairs = pairs[~shared]
    p = positions[tris]
    lo, hi = p.min(axis=1), p.max(axis=1)
    overlap = np.all(
        (lo[pairs[:, 0]] <= hi[pairs[:, 1]]) & (lo[pairs[:, 1]] <= hi[pairs[:, 0]]), axis=1
    )
    pairs = pairs[overlap]
    scale = float(np.ptp(positions, axis=0).max()) or 1.0
    hits = []
    for start in range(0, len(pairs), _CHUNK):
        chunk = pairs[start : start + _CHUNK]
        ta, tb = p[chunk[:, 0]], p[chunk[:, 1]]
        hit = _edges_pierce(ta, tb, scale) | _edges_pierce(tb, ta, scale)
        hits.append(chunk[hit])
    return np.concatenate(hits) if hits else np.zeros((0, 2), np.int64)


def _edges_pierce(
    edges_of: NDArray[np.float64], tri: NDArray[np.float64], scale: float
) -> NDArray[np.bool_]:
    """For each pair, whether an edge of ``edges_of`` pierces the interior of ``tri``."""
    eps = 1e-9
    a, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    out = np.zeros(len(tri), bool)
    for k in range(3):
        p0 = edges_of[:, k]
        d = edges_of[:, (k + 1) % 3] - p0
        h = np.cross(d, e2)
        det = np.einsum("ij,ij->i", e1, h)
        ok = np.abs(det) > 1e-12 * scale**2 * np.linalg.norm(d, axis=1) / scale
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = p0 - a
        u = inv * np.einsum("ij,ij->i", s, h)
        q = np.cross(s, e1)
        v = inv * np.einsum("ij,ij->i", d, q)
        t = inv * np.einsum("ij,ij->i", e2, q)
        out |= ok & (u > eps) & (v > eps) & (u + v < 1 - eps) & (t > eps) & (t < 1 - eps)
    return out


def self_intersection_report(
    positions: NDArray[np.float64], triangles: NDArray[np.integer]
) -> dict[str, Any]:
    """The JSON block of ``cleave mesh info``: crossing triangle pairs (cheap screen)."""
    pairs = crossing_pairs(positions, triangles)
    return {
        "method": "grid candidates, non-adjacent triangle pairs, edge-triangle piercing",
        "checked": pairs is not None,
        "crossing_triangle_pairs": None if pairs is None else len(pairs),
    }
