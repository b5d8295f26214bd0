"""Triangulation of the fast cut's planar regions (the loops of
:func:`cleave.engine._walk_kernel.walk`), all regions at once.

A region without loops has no triangles, a single three-key loop is its own triangle;
every other region is projected on its plane, the regions moved apart, and all of them
are triangulated by one call of manifold3d's triangulator (polygons with holes).
"""

from __future__ import annotations

from typing import Any

import manifold3d as m3
import numba as nb
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


class WalkError(Exception):
    """The chains are inconsistent (a degenerate configuration): use the fallback."""


@nb.njit(cache=True)
def _basis(normals: np.ndarray, r: int, out: np.ndarray) -> None:
    """``out`` (3, 2): columns u, v, the tangent basis of
    :func:`cleave.engine.uv.plane_basis` for the normal ``normals[r]``."""
    n0, n1, n2 = normals[r, 0], normals[r, 1], normals[r, 2]
    ln = (n0 * n0 + n1 * n1 + n2 * n2) ** 0.5
    n0, n1, n2 = n0 / ln, n1 / ln, n2 / ln
    a0, a1, a2 = abs(n0), abs(n1), abs(n2)
    ax0, ax1, ax2 = 0.0, 0.0, 0.0
    if a0 <= a1 and a0 <= a2:
        ax0 = 1.0
    elif a1 <= a2:
        ax1 = 1.0
    else:
        ax2 = 1.0
    u0 = n1 * ax2 - n2 * ax1
    u1 = n2 * ax0 - n0 * ax2
    u2 = n0 * ax1 - n1 * ax0
    lu = (u0 * u0 + u1 * u1 + u2 * u2) ** 0.5
    u0, u1, u2 = u0 / lu, u1 / lu, u2 / lu
    out[0, 0] = u0
    out[1, 0] = u1
    out[2, 0] = u2
    out[0, 1] = n1 * u2 - n2 * u1
    out[1, 1] = n2 * u0 - n0 * u2
    out[2, 1] = n0 * u1 - n1 * u0


@nb.njit(cache=True)
def _prepare(
    loop_keys: np.ndarray,
    loop_off: np.ndarray,
    region_loop_off: np.ndarray,
    kpos: np.ndarray,
    normals: np.ndarray,
) -> tuple[Any, ...]:
    """The regions for manifold3d: ``(batched, pts, loop_lens, vowner)``: per region
    whether it is batched; the batched loops' points in their plane's (u, v) basis (each
    region moved along x by twice the previous one's size), the loop lengths and every
    point's region."""
    n_r = region_loop_off.shape[0] - 1
    batched = np.zeros(n_r, dtype=np.bool_)
    n_pts = 0
    n_loops = 0
    for r in range(n_r):
        l0 = region_loop_off[r]
        l1 = region_loop_off[r + 1]
        if l1 == l0:
            continue
        if l1 - l0 == 1 and loop_off[l0 + 1] - loop_off[l0] == 3:
            continue
        batched[r] = True
        n_pts += loop_off[l1] - loop_off[l0]
        n_loops += l1 - l0
    pts = np.empty((n_pts, 2))
    loop_lens = np.empty(n_loops, dtype=np.int64)
    vowner = np.empty(n_pts, dtype=np.int64)
    basis = np.empty((3, 2))
    cursor = 0.0
    q = 0
    ql = 0
    for r in range(n_r):
        if not batched[r]:
            continue
        _basis(normals, r, basis)
        l0 = region_loop_off[r]
        l1 = region_loop_off[r + 1]
        for li in range(l0, l1):
            loop_lens[ql] = loop_off[li + 1] - loop_off[li]
            ql += 1
        q0 = q
        lo0, lo1, hi0, hi1 = np.inf, np.inf, -np.inf, -np.inf
        for i in range(loop_off[l0], loop_off[l1]):
            k = loop_keys[i]
            x = kpos[k, 0] * basis[0, 0] + kpos[k, 1] * basis[1, 0] + kpos[k, 2] * basis[2, 0]
            y = kpos[k, 0] * basis[0, 1] + kpos[k, 1] * basis[1, 1] + kpos[k, 2] * basis[2, 1]
            pts[q, 0] = x
            pts[q, 1] = y
            vowner[q] = r
            q += 1
            lo0 = min(lo0, x)
            lo1 = min(lo1, y)
            hi0 = max(hi0, x)
            hi1 = max(hi1, y)
        size = max(hi0 - lo0, hi1 - lo1)
        sx = cursor - lo0
        sy = 0.0 - lo1
        for i in range(q0, q):
            pts[i, 0] += sx
            pts[i, 1] += sy
        cursor += 2.0 * size + 1e-9
    return batched, pts, loop_lens, vowner


@nb.njit(cache=True)
def _collect(
    tri: np.ndarray,
    vowner: np.ndarray,
    batched: np.ndarray,
    loop_keys: np.ndarray,
    loop_off: np.ndarray,
    region_loop_off: np.ndarray,
) -> tuple[Any, ...]:
    """Every region's triangles (key triples, CSR by region): ``(status, out, off)``;
    status 1 when a manifold3d triangle spans two regions."""
    n_r = batched.shape[0]
    off = np.zeros(n_r + 1, dtype=np.int64)
    # the batched points' keys, in projection order
    bkeys = np.empty(vowner.shape[0], dtype=np.int64)
    q = 0
    for r in range(n_r):
        if batched[r]:
            l0 = region_loop_off[r]
            l1 = region_loop_off[r + 1]
            for i in range(loop_off[l0], loop_off[l1]):
                bkeys[q] = loop_keys[i]
                q += 1
    count = np.zeros(n_r, dtype=np.int64)
    for j in range(tri.shape[0]):
        r = vowner[tri[j, 0]]
        if vowner[tri[j, 1]] != r or vowner[tri[j, 2]] != r:
            return 1, np.zeros((0, 3), dtype=np.int64), off
        count[r] += 1
    for r in range(n_r):
        if not batched[r]:
            l0 = region_loop_off[r]
            if region_loop_off[r + 1] > l0:
                count[r] = 1
        off[r + 1] = off[r] + count[r]
    out = np.empty((off[n_r], 3), dtype=np.int64)
    fill = off[:-1].copy()
    for j in range(tri.shape[0]):
        r = vowner[tri[j, 0]]
        i = fill[r]
        out[i, 0] = bkeys[tri[j, 0]]
        out[i, 1] = bkeys[tri[j, 1]]
        out[i, 2] = bkeys[tri[j, 2]]
        fill[r] = i + 1
    for r in range(n_r):
        if not batched[r] and count[r] == 1:
            s = loop_off[region_loop_off[r]]
            i = off[r]
            out[i, 0] = loop_keys[s]
            out[i, 1] = loop_keys[s + 1]
            out[i, 2] = loop_keys[s + 2]
    return 0, out, off


def triangulate_regions(
    loop_keys: IntArray,
    loop_off: IntArray,
    region_loop_off: IntArray,
    kpos: FloatArray,
    normals: FloatArray,
) -> tuple[IntArray, IntArray]:
    """The triangles (key triples) of every region (CSR offsets by region): each region
    bounded by its loops (outer counter-clockwise, holes clockwise about its normal)."""
    batched, pts, loop_lens, vowner = _prepare(
        loop_keys, loop_off, region_loop_off, kpos, np.ascontiguousarray(normals)
    )
    if len(loop_lens):
        polys = np.split(pts, np.cumsum(loop_lens)[:-1])
        tri = np.asarray(m3.triangulate(polys), dtype=np.int64).reshape(-1, 3)
    else:
        tri = np.zeros((0, 3), dtype=np.int64)
    status, out, off = _collect(
        np.ascontiguousarray(tri), vowner, batched, loop_keys, loop_off, region_loop_off
    )
    if status != 0:
        raise WalkError("a triangle spans two regions")
    return out, off
