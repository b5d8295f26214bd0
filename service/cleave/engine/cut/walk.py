"""Triangulation of the fast cut's planar regions (the loops of
:func:`cleave.engine.cut._walk_kernel.walk`), all regions at once.

A region without loops has no triangles, a single three-key loop is its own triangle.
Every other region is projected on its plane; a single loop is ear-clipped with
certified orientations (:mod:`cleave.engine.cut._walk_earcut`), and so is each loop of a
region whose loops are all counter-clockwise (separate pieces of one cell face); the
regions with holes, and the loops the ear clipper gives up on, are moved apart and
triangulated by one call of manifold3d's triangulator (polygons with holes).
"""

from __future__ import annotations

from typing import Any

import manifold3d as m3
import numba as nb
import numpy as np
from numpy.typing import NDArray

from cleave.engine.attributes._attr_kernel import tangent_basis
from cleave.engine.cut._walk_earcut import earclip

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


class WalkError(Exception):
    """The chains are inconsistent (a degenerate configuration): use the fallback."""


@nb.njit(cache=True)
def _basis(normals: np.ndarray, r: int, out: np.ndarray) -> None:
    """``out`` (3, 2): columns u, v, the tangent basis of
    :func:`cleave.engine.attributes.uv.plane_basis` for the normal ``normals[r]``."""
    n0, n1, n2 = normals[r, 0], normals[r, 1], normals[r, 2]
    ln = (n0 * n0 + n1 * n1 + n2 * n2) ** 0.5
    u0, u1, u2, v0, v1, v2 = tangent_basis(n0 / ln, n1 / ln, n2 / ln)
    out[0, 0], out[1, 0], out[2, 0] = u0, u1, u2
    out[0, 1], out[1, 1], out[2, 1] = v0, v1, v2


#: Regions up to this many points without holes are ear-clipped (larger ones, and
#: regions with holes, go to manifold3d).
EAR_MAX = 4096


@nb.njit(cache=True)
def _prepare(
    loop_keys: np.ndarray,
    loop_off: np.ndarray,
    region_loop_off: np.ndarray,
    kpos: np.ndarray,
    normals: np.ndarray,
) -> tuple[Any, ...]:
    """Every region's way and points: ``(mode, pts, size)``; ``mode`` 0 without loops, 1
    a single triangle, 2 ear-clipped, 3 manifold3d; ``pts`` row ``i`` is loop key ``i``
    in its plane's (u, v) basis, relative to its region's lower corner (``size``: the
    region's extent); ear regions that fail are moved to mode 3."""
    n_r = region_loop_off.shape[0] - 1
    mode = np.zeros(n_r, dtype=np.int64)
    pts = np.zeros((loop_keys.shape[0], 2))
    size = np.zeros(n_r)
    basis = np.empty((3, 2))
    for r in range(n_r):
        l0 = region_loop_off[r]
        l1 = region_loop_off[r + 1]
        if l1 == l0:
            continue
        p0 = loop_off[l0]
        p1 = loop_off[l1]
        if l1 - l0 == 1 and p1 - p0 == 3:
            mode[r] = 1
            continue
        mode[r] = 2 if p1 - p0 <= EAR_MAX else 3
        _basis(normals, r, basis)
        lo0, lo1, hi0, hi1 = np.inf, np.inf, -np.inf, -np.inf
        for i in range(p0, p1):
            k = loop_keys[i]
            x = kpos[k, 0] * basis[0, 0] + kpos[k, 1] * basis[1, 0] + kpos[k, 2] * basis[2, 0]
            y = kpos[k, 0] * basis[0, 1] + kpos[k, 1] * basis[1, 1] + kpos[k, 2] * basis[2, 1]
            pts[i, 0] = x
            pts[i, 1] = y
            lo0 = min(lo0, x)
            lo1 = min(lo1, y)
            hi0 = max(hi0, x)
            hi1 = max(hi1, y)
        size[r] = max(hi0 - lo0, hi1 - lo1)
        for i in range(p0, p1):
            pts[i, 0] -= lo0
            pts[i, 1] -= lo1
        # several loops are ear-clipped one by one when all are counter-clockwise (then
        # none is a hole, and on a surface without self-crossings none can nest in
        # another; where the surface crosses itself, the loops' triangles overlap as the
        # surface does, and the fragments stay closed); with holes: manifold3d
        for li in range(l0, l1):
            if (
                mode[r] == 2
                and l1 - l0 > 1
                and not _twice_area(pts, loop_off[li], loop_off[li + 1]) > 0.0
            ):
                mode[r] = 3
    return mode, pts, size


@nb.njit(cache=True)
def _twice_area(pts: np.ndarray, p0: int, p1: int) -> float:
    """Twice the signed area of the loop ``pts[p0:p1]`` (counter-clockwise positive)."""
    acc = 0.0
    for i in range(p0, p1):
        j = i + 1 if i + 1 < p1 else p0
        acc += pts[i, 0] * pts[j, 1] - pts[i, 1] * pts[j, 0]
    return acc


@nb.njit(cache=True)
def _ears(
    mode: np.ndarray,
    pts: np.ndarray,
    loop_off: np.ndarray,
    region_loop_off: np.ndarray,
    loop_keys: np.ndarray,
) -> tuple[Any, ...]:
    """The ear-clipped regions' triangles (key triples, CSR by region: ``(tri, off)``);
    regions that fail move to mode 3 (``mode`` is updated)."""
    n_r = mode.shape[0]
    off = np.zeros(n_r + 1, dtype=np.int64)
    total = 0
    for r in range(n_r):
        if mode[r] == 2:
            for li in range(region_loop_off[r], region_loop_off[r + 1]):
                total += max(loop_off[li + 1] - loop_off[li] - 2, 0)
    local = np.empty((max(total, 1), 3), dtype=np.int64)
    tri = np.empty((max(total, 1), 3), dtype=np.int64)
    q = 0
    for r in range(n_r):
        if mode[r] == 2:
            q0 = q
            for li in range(region_loop_off[r], region_loop_off[r + 1]):
                p0 = loop_off[li]
                m = loop_off[li + 1] - p0
                if not earclip(pts, p0, m, local, q):
                    mode[r] = 3
                    q = q0
                    break
                for j in range(q, q + m - 2):
                    tri[j, 0] = loop_keys[local[j, 0]]
                    tri[j, 1] = loop_keys[local[j, 1]]
                    tri[j, 2] = loop_keys[local[j, 2]]
                q += m - 2
        off[r + 1] = q
    return tri[:q], off


@nb.njit(cache=True)
def _batch(
    mode: np.ndarray,
    pts: np.ndarray,
    size: np.ndarray,
    loop_off: np.ndarray,
    region_loop_off: np.ndarray,
) -> tuple[Any, ...]:
    """The manifold3d regions' points, each region moved along x by twice the previous
    one's size: ``(pts, loop_lens, vowner, vrow)`` (point region, point row in ``pts``)."""
    n_r = mode.shape[0]
    n_pts = 0
    n_loops = 0
    for r in range(n_r):
        if mode[r] == 3:
            n_pts += loop_off[region_loop_off[r + 1]] - loop_off[region_loop_off[r]]
            n_loops += region_loop_off[r + 1] - region_loop_off[r]
    out = np.empty((n_pts, 2))
    loop_lens = np.empty(n_loops, dtype=np.int64)
    vowner = np.empty(n_pts, dtype=np.int64)
    vrow = np.empty(n_pts, dtype=np.int64)
    cursor = 0.0
    q = 0
    ql = 0
    for r in range(n_r):
        if mode[r] != 3:
            continue
        l0 = region_loop_off[r]
        l1 = region_loop_off[r + 1]
        for li in range(l0, l1):
            loop_lens[ql] = loop_off[li + 1] - loop_off[li]
            ql += 1
        for i in range(loop_off[l0], loop_off[l1]):
            out[q, 0] = pts[i, 0] + cursor
            out[q, 1] = pts[i, 1]
            vowner[q] = r
            vrow[q] = i
            q += 1
        cursor += 2.0 * size[r] + 1e-9
    return out, loop_lens, vowner, vrow


@nb.njit(cache=True)
def _collect(
    tri: np.ndarray,
    vowner: np.ndarray,
    vrow: np.ndarray,
    mode: np.ndarray,
    ear_tri: np.ndarray,
    ear_off: np.ndarray,
    loop_keys: np.ndarray,
    loop_off: np.ndarray,
    region_loop_off: np.ndarray,
) -> tuple[Any, ...]:
    """Every region's triangles (key triples, CSR by region): ``(status, out, off)``;
    status 1 when a manifold3d triangle spans two regions."""
    n_r = mode.shape[0]
    off = np.zeros(n_r + 1, dtype=np.int64)
    count = np.zeros(n_r, dtype=np.int64)
    for j in range(tri.shape[0]):
        r = vowner[tri[j, 0]]
        if vowner[tri[j, 1]] != r or vowner[tri[j, 2]] != r:
            return 1, np.zeros((0, 3), dtype=np.int64), off
        count[r] += 1
    for r in range(n_r):
        if mode[r] == 1:
            count[r] = 1
        elif mode[r] == 2:
            count[r] = ear_off[r + 1] - ear_off[r]
        off[r + 1] = off[r] + count[r]
    out = np.empty((off[n_r], 3), dtype=np.int64)
    fill = off[:-1].copy()
    for j in range(tri.shape[0]):
        r = vowner[tri[j, 0]]
        i = fill[r]
        out[i, 0] = loop_keys[vrow[tri[j, 0]]]
        out[i, 1] = loop_keys[vrow[tri[j, 1]]]
        out[i, 2] = loop_keys[vrow[tri[j, 2]]]
        fill[r] = i + 1
    for r in range(n_r):
        if mode[r] == 1:
            s = loop_off[region_loop_off[r]]
            i = off[r]
            out[i, 0] = loop_keys[s]
            out[i, 1] = loop_keys[s + 1]
            out[i, 2] = loop_keys[s + 2]
        elif mode[r] == 2:
            i = off[r]
            for j in range(ear_off[r], ear_off[r + 1]):
                out[i, 0] = ear_tri[j, 0]
                out[i, 1] = ear_tri[j, 1]
                out[i, 2] = ear_tri[j, 2]
                i += 1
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
    mode, pts, size = _prepare(
        loop_keys, loop_off, region_loop_off, kpos, np.ascontiguousarray(normals)
    )
    ear_tri, ear_off = _ears(mode, pts, loop_off, region_loop_off, loop_keys)
    bpts, loop_lens, vowner, vrow = _batch(mode, pts, size, loop_off, region_loop_off)
    if len(loop_lens):
        polys = np.split(bpts, np.cumsum(loop_lens)[:-1])
        tri = np.asarray(m3.triangulate(polys), dtype=np.int64).reshape(-1, 3)
    else:
        tri = np.zeros((0, 3), dtype=np.int64)
    status, out, off = _collect(
        np.ascontiguousarray(tri),
        vowner,
        vrow,
        mode,
        ear_tri,
        ear_off,
        loop_keys,
        loop_off,
        region_loop_off,
    )
    if status != 0:
        raise WalkError("a triangle spans two regions")
    return out, off
