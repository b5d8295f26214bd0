"""Numba kernel: merge triangle corners with equal position index and attribute bits."""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np

from cleave.engine.physics._kdop_kernel import edge_cross


@nb.njit(cache=True)
def dedupe(pidx: np.ndarray, bits: np.ndarray) -> Any:
    """``(first, corner_vertex)``: the first corner of every distinct (pidx, bits) row, in
    order of first appearance, and each corner's vertex number."""
    n = pidx.shape[0]
    size = 1
    while size < 2 * n + 2:
        size *= 2
    table = np.full(size, -1, dtype=np.int64)
    first = np.empty(n, dtype=np.int64)
    vert = np.empty(n, dtype=np.int64)
    count = 0
    w = bits.shape[1]
    for i in range(n):
        h = np.uint64(pidx[i]) * np.uint64(0x9E3779B97F4A7C15)
        for j in range(w):
            h = (h ^ np.uint64(bits[i, j])) * np.uint64(0x100000001B3)
        slot = np.int64(h & np.uint64(size - 1))
        while True:
            e = table[slot]
            if e < 0:
                table[slot] = count
                first[count] = i
                vert[i] = count
                count += 1
                break
            f = first[e]
            same = pidx[f] == pidx[i]
            if same:
                for j in range(w):
                    if bits[f, j] != bits[i, j]:
                        same = False
                        break
            if same:
                vert[i] = e
                break
            slot = (slot + 1) & (size - 1)
    return first[:count], vert


@nb.njit(cache=True, inline="always")
def _unit_normal(
    pos: np.ndarray, tri: np.ndarray, nrm: np.ndarray, t: int, k: int, out: np.ndarray
) -> None:
    """Corner ``(t, k)``'s normal made unit, into ``out[t, k]``: a zero (or non-finite)
    normal becomes the flat triangle normal (``(0, 0, 1)`` for a degenerate triangle),
    others not unit to 1e-6 are renormalised (in float64)."""
    x, y, z = nrm[t, k, 0], nrm[t, k, 1], nrm[t, k, 2]
    len2 = x * x + y * y + z * z
    if not len2 > np.float32(1e-12):
        g0, g1, g2 = edge_cross(pos, tri[t, 0], tri[t, 1], tri[t, 2])
        ln = max(np.sqrt(g0 * g0 + g1 * g1 + g2 * g2), 1e-300)
        x, y, z = np.float32(g0 / ln), np.float32(g1 / ln), np.float32(g2 / ln)
        len2 = x * x + y * y + z * z
        if not len2 > np.float32(1e-12):
            x, y, z = np.float32(0.0), np.float32(0.0), np.float32(1.0)
            len2 = np.float32(1.0)
    if abs(len2 - np.float32(1.0)) > np.float32(1e-6):
        xx, yy, zz = np.float64(x), np.float64(y), np.float64(z)
        ln = np.sqrt(xx * xx + yy * yy + zz * zz)
        x, y, z = np.float32(xx / ln), np.float32(yy / ln), np.float32(zz / ln)
    out[t, k, 0] = x
    out[t, k, 1] = y
    out[t, k, 2] = z


@nb.njit(cache=True, nogil=True)
def render_vertices(
    pos: np.ndarray,
    tri: np.ndarray,
    nrm: np.ndarray,
    uv: np.ndarray,
    mats: np.ndarray,
    n_mats: int,
    origin: np.ndarray,
) -> Any:
    """Indexed render vertices of a triangle soup with corner attributes: corners with
    the same position index and bit-identical (unit) normal and UV share a vertex,
    numbered in order of first appearance. ``nrm`` ``(n, 3, 3)`` and ``uv`` ``(n, 3, 2)``
    are float32 (read only), ``mats`` the triangles' materials (``< n_mats``; else
    ``count`` is -1).

    Returns ``(blob, count, sizes, bounds)``: one byte block holding the ``count``
    float32 positions relative to ``origin``, then the normals, the UVs, and the uint32
    indices ``(n, 3)`` grouped by material (ascending, each group in triangle order);
    the group sizes ``(n_mats,)``; the positions' min and max per axis ``(2, 3)``."""
    n = tri.shape[0]
    for t in range(n):
        if mats[t] < 0 or mats[t] >= n_mats:
            return (
                np.empty(0, dtype=np.uint8),
                -1,
                np.zeros(n_mats, dtype=np.int64),
                np.empty((2, 3)),
            )
    unit = np.empty((n, 3, 3), dtype=np.float32)
    nb_ = unit.view(np.uint32)
    ub = uv.view(np.uint32)
    # render vertices with the same position form a chain from head[p]
    head = np.full(pos.shape[0], -1, dtype=np.int64)
    nxt = np.empty(3 * n, dtype=np.int64)
    first = np.empty(3 * n, dtype=np.int64)
    vert = np.empty((n, 3), dtype=np.uint32)
    count = 0
    for t in range(n):
        for k in range(3):
            x, y, z = nrm[t, k, 0], nrm[t, k, 1], nrm[t, k, 2]
            if abs(x * x + y * y + z * z - np.float32(1.0)) <= np.float32(1e-6):
                unit[t, k, 0] = x  # already unit (the common case, kept apart: 2x faster)
                unit[t, k, 1] = y
                unit[t, k, 2] = z
            else:
                _unit_normal(pos, tri, nrm, t, k, unit)
            p = tri[t, k]
            e = head[p]
            last = -1
            while e >= 0:
                f = first[e]
                ft = f // 3
                fk = f - 3 * ft
                if (
                    nb_[ft, fk, 0] == nb_[t, k, 0]
                    and nb_[ft, fk, 1] == nb_[t, k, 1]
                    and nb_[ft, fk, 2] == nb_[t, k, 2]
                    and ub[ft, fk, 0] == ub[t, k, 0]
                    and ub[ft, fk, 1] == ub[t, k, 1]
                ):
                    break
                last = e
                e = nxt[e]
            if e < 0:
                e = count
                first[e] = 3 * t + k
                nxt[e] = -1
                if last < 0:
                    head[p] = e
                else:
                    nxt[last] = e
                count += 1
            vert[t, k] = e
    # one block, as the GLB's binary chunk holds it: positions, normals, UVs, indices
    blob = np.empty(32 * count + 12 * n, dtype=np.uint8)
    opos = blob[: 12 * count].view(np.float32).reshape((count, 3))
    onrm = blob[12 * count : 24 * count].view(np.float32).reshape((count, 3))
    ouv = blob[24 * count : 32 * count].view(np.float32).reshape((count, 2))
    idx = blob[32 * count :].view(np.uint32).reshape((n, 3))
    bounds = np.empty((2, 3))
    bounds[0, :] = np.inf
    bounds[1, :] = -np.inf
    for v in range(count):
        c = first[v]
        t = c // 3
        k = c - 3 * t
        q = tri[t, k]
        for d in range(3):
            x = np.float32(pos[q, d] - origin[d])
            opos[v, d] = x
            bounds[0, d] = min(bounds[0, d], x)
            bounds[1, d] = max(bounds[1, d], x)
            onrm[v, d] = unit[t, k, d]
        for d in range(2):
            ouv[v, d] = uv[t, k, d]
    # counting sort of the triangles by material (stable)
    sizes = np.zeros(n_mats, dtype=np.int64)
    for t in range(n):
        sizes[mats[t]] += 1
    at = np.empty(n_mats, dtype=np.int64)
    run = 0
    for m in range(n_mats):
        at[m] = run
        run += sizes[m]
    for t in range(n):
        r = at[mats[t]]
        at[mats[t]] = r + 1
        for k in range(3):
            idx[r, k] = vert[t, k]
    return blob, count, sizes, bounds
