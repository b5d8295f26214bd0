"""Ear clipping of simple polygons (numba), for the fast cut's single-loop regions.

Only ears whose orientation is *certified* counter-clockwise (Shewchuk's static error
bound for the 2D orientation determinant) are cut, and the last triangle must be
certified too. Every cut keeps the remaining chain's boundary, so the triangles' chain
has the polygon's boundary; triangles that are all strictly counter-clockwise then cover
a polygon of winding number 0/1 exactly once: a valid triangulation, whatever the
emptiness tests decided. When no certified ear is left (collinear or nearly degenerate
configurations, self-touching loops) the polygon is reported as failed, and the caller
uses manifold3d's triangulator for it.
"""

from __future__ import annotations

import numba as nb
import numpy as np

#: Shewchuk's ``ccwerrboundA``: (3 + 16 eps) eps.
_CCW_BOUND = 3.3306690738754716e-16


@nb.njit(cache=True, inline="always")
def _orient(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> float:
    return (ax - cx) * (by - cy) - (ay - cy) * (bx - cx)


@nb.njit(cache=True, inline="always")
def _ccw_certain(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> bool:
    """Whether (a, b, c) is counter-clockwise, with the sign of the floating-point
    determinant certified by the static error bound."""
    detl = (ax - cx) * (by - cy)
    detr = (ay - cy) * (bx - cx)
    return detl - detr > _CCW_BOUND * (abs(detl) + abs(detr))


@nb.njit(cache=True)
def earclip(pts: np.ndarray, s0: int, n: int, out: np.ndarray, q0: int) -> bool:
    """Triangulate the simple counter-clockwise polygon ``pts[s0:s0 + n]`` into
    ``out[q0:q0 + n - 2]`` (indices into ``pts``); ``False`` when it cannot be done
    with certified ears (``out`` rows then undefined)."""
    if n < 3:
        return False
    prv = np.empty(n, dtype=np.int64)
    nxt = np.empty(n, dtype=np.int64)
    reflex = np.zeros(n, dtype=np.bool_)
    rlist = np.empty(n, dtype=np.int64)
    nr = 0
    ndead = 0
    for i in range(n):
        prv[i] = i - 1 if i > 0 else n - 1
        nxt[i] = i + 1 if i + 1 < n else 0
    x = pts[s0 : s0 + n, 0]
    y = pts[s0 : s0 + n, 1]
    for i in range(n):
        a = prv[i]
        c = nxt[i]
        if not _ccw_certain(x[a], y[a], x[i], y[i], x[c], y[c]):
            reflex[i] = True
            rlist[nr] = i
            nr += 1
    remaining = n
    q = q0
    i = 0
    stall = 0
    while remaining > 3:
        a = prv[i]
        c = nxt[i]
        ax, ay, bx, by, cx, cy = x[a], y[a], x[i], y[i], x[c], y[c]
        # certified now (a vertex's neighbours change as ears go)
        ear = not reflex[i] and _ccw_certain(ax, ay, bx, by, cx, cy)
        if ear:
            for j in range(nr):
                r = rlist[j]
                if not reflex[r] or r in (a, c):
                    continue
                px, py = x[r], y[r]
                if (
                    _orient(ax, ay, bx, by, px, py) >= 0.0
                    and _orient(bx, by, cx, cy, px, py) >= 0.0
                    and _orient(cx, cy, ax, ay, px, py) >= 0.0
                ):
                    ear = False
                    break
        if not ear:
            i = c
            stall += 1
            if stall > remaining:
                return False
            continue
        out[q, 0] = s0 + a
        out[q, 1] = s0 + i
        out[q, 2] = s0 + c
        q += 1
        nxt[a] = c
        prv[c] = a
        remaining -= 1
        for v in (a, c):
            if reflex[v]:
                pa = prv[v]
                pc = nxt[v]
                if _ccw_certain(x[pa], y[pa], x[v], y[v], x[pc], y[pc]):
                    reflex[v] = False
                    ndead += 1
        # compact the reflex list when it is mostly dead (a clipped vertex is never
        # reflex: only reflex vertices that became convex leave it)
        if 2 * ndead > nr:
            k = 0
            for j in range(nr):
                r = rlist[j]
                if reflex[r]:
                    rlist[k] = r
                    k += 1
            nr = k
            ndead = 0
        i = c
        stall = 0
    a = prv[i]
    c = nxt[i]
    if not _ccw_certain(x[a], y[a], x[i], y[i], x[c], y[c]):
        return False
    out[q, 0] = s0 + a
    out[q, 1] = s0 + i
    out[q, 2] = s0 + c
    return True
