"""Numba kernel: the vertices and triangles of a k-DOP (intersection of support planes)."""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np


@nb.njit(cache=True)
def kdop_corners(dirs: np.ndarray) -> Any:
    """``(triples, inverse)``: every triple ``i < j < k`` of independent directions and the
    inverse of the matrix of its three rows (a k-DOP's corner candidates, per direction
    set)."""
    m = dirs.shape[0]
    triples = np.empty((m * m * m, 3), dtype=np.int64)
    inverse = np.empty((m * m * m, 3, 3))
    nt = 0
    for i in range(m):
        for j in range(i + 1, m):
            for k in range(j + 1, m):
                a0, a1, a2 = dirs[i, 0], dirs[i, 1], dirs[i, 2]
                b0, b1, b2 = dirs[j, 0], dirs[j, 1], dirs[j, 2]
                c0, c1, c2 = dirs[k, 0], dirs[k, 1], dirs[k, 2]
                det = a0 * (b1 * c2 - b2 * c1) - a1 * (b0 * c2 - b2 * c0) + a2 * (b0 * c1 - b1 * c0)
                if abs(det) < 1e-9:
                    continue
                triples[nt, 0], triples[nt, 1], triples[nt, 2] = i, j, k
                # x = inverse @ (s_i, s_j, s_k), by Cramer's rule
                inv = inverse[nt]
                inv[0, 0] = (b1 * c2 - b2 * c1) / det
                inv[0, 1] = (a2 * c1 - a1 * c2) / det
                inv[0, 2] = (a1 * b2 - a2 * b1) / det
                inv[1, 0] = (b2 * c0 - b0 * c2) / det
                inv[1, 1] = (a0 * c2 - a2 * c0) / det
                inv[1, 2] = (a2 * b0 - a0 * b2) / det
                inv[2, 0] = (b0 * c1 - b1 * c0) / det
                inv[2, 1] = (a1 * c0 - a0 * c1) / det
                inv[2, 2] = (a0 * b1 - a1 * b0) / det
                nt += 1
    return triples[:nt].copy(), inverse[:nt].copy()


@nb.njit(cache=True)
def kdop(
    dirs: np.ndarray, support: np.ndarray, tol: float, triples: np.ndarray, inverse: np.ndarray
) -> Any:
    """``(vertices, triangles)`` of ``{x : dirs @ x <= support}`` (bounded), triangles
    outward; every vertex is a solution of three planes inside all the others
    (``triples``/``inverse``: :func:`kdop_corners` of ``dirs``)."""
    m = dirs.shape[0]
    cap = 4096
    pts = np.empty((cap, 3))
    npts = 0
    last = 0
    for t in range(triples.shape[0]):
        si, sj, sk = support[triples[t, 0]], support[triples[t, 1]], support[triples[t, 2]]
        inv = inverse[t]
        x = inv[0, 0] * si + inv[0, 1] * sj + inv[0, 2] * sk
        y = inv[1, 0] * si + inv[1, 1] * sj + inv[1, 2] * sk
        z = inv[2, 0] * si + inv[2, 1] * sj + inv[2, 2] * sk
        # the plane that cut off the last candidate is the likeliest to cut this one
        q = last
        if dirs[q, 0] * x + dirs[q, 1] * y + dirs[q, 2] * z > support[q] + tol:
            continue
        ok = True
        for q in range(m):
            if dirs[q, 0] * x + dirs[q, 1] * y + dirs[q, 2] * z > support[q] + tol:
                ok = False
                last = q
                break
        if not ok:
            continue
        dup = False
        for p in range(npts):
            if (
                abs(pts[p, 0] - x) <= tol
                and abs(pts[p, 1] - y) <= tol
                and abs(pts[p, 2] - z) <= tol
            ):
                dup = True
                break
        if dup or npts >= cap:
            continue
        pts[npts, 0] = x
        pts[npts, 1] = y
        pts[npts, 2] = z
        npts += 1
    tris = np.empty((8 * npts + 8, 3), dtype=np.int64)
    nt = 0
    on = np.empty(npts, dtype=np.int64)
    ang = np.empty(npts)
    for q in range(m):
        cnt = 0
        for p in range(npts):
            if (
                abs(
                    dirs[q, 0] * pts[p, 0]
                    + dirs[q, 1] * pts[p, 1]
                    + dirs[q, 2] * pts[p, 2]
                    - support[q]
                )
                <= tol
            ):
                on[cnt] = p
                cnt += 1
        if cnt < 3:
            continue
        cx = 0.0
        cy = 0.0
        cz = 0.0
        for r in range(cnt):
            cx += pts[on[r], 0]
            cy += pts[on[r], 1]
            cz += pts[on[r], 2]
        cx /= cnt
        cy /= cnt
        cz /= cnt
        n0, n1, n2 = dirs[q, 0], dirs[q, 1], dirs[q, 2]
        # in-plane basis u, v with u x v = n
        if abs(n0) < 0.9:
            u0, u1, u2 = 0.0, n2, -n1
        else:
            u0, u1, u2 = -n2, 0.0, n0
        lu = np.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
        u0 /= lu
        u1 /= lu
        u2 /= lu
        v0 = n1 * u2 - n2 * u1
        v1 = n2 * u0 - n0 * u2
        v2 = n0 * u1 - n1 * u0
        for r in range(cnt):
            dx = pts[on[r], 0] - cx
            dy = pts[on[r], 1] - cy
            dz = pts[on[r], 2] - cz
            ang[r] = np.arctan2(dx * v0 + dy * v1 + dz * v2, dx * u0 + dy * u1 + dz * u2)
        order = np.argsort(ang[:cnt])
        for r in range(1, cnt - 1):
            if nt >= tris.shape[0]:
                break
            tris[nt, 0] = on[order[0]]
            tris[nt, 1] = on[order[r]]
            tris[nt, 2] = on[order[r + 1]]
            nt += 1
    return pts[:npts].copy(), tris[:nt].copy()


@nb.njit(cache=True)
def polyhedral_integrals(p: np.ndarray, t: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Eberly's ten polyhedral integrals (1, x, y, z, x², y², z², xy, yz, zx; not yet
    scaled) of a closed mesh, about ``ref``."""
    out = np.zeros(10)
    accumulate_integrals(out, p, t, 0, t.shape[0], 0, ref)
    return out


@nb.njit(cache=True, inline="always")
def accumulate_integrals(
    out: np.ndarray, p: np.ndarray, t: np.ndarray, r0: int, r1: int, base: int, ref: np.ndarray
) -> None:
    """Add the integrals of triangles ``t[r0:r1]`` (vertex indices offset by ``base``)
    about ``ref`` to ``out``."""
    for r in range(r0, r1):
        i0, i1, i2 = base + t[r, 0], base + t[r, 1], base + t[r, 2]
        x0, y0, z0 = p[i0, 0] - ref[0], p[i0, 1] - ref[1], p[i0, 2] - ref[2]
        x1, y1, z1 = p[i1, 0] - ref[0], p[i1, 1] - ref[1], p[i1, 2] - ref[2]
        x2, y2, z2 = p[i2, 0] - ref[0], p[i2, 1] - ref[1], p[i2, 2] - ref[2]
        a1, b1, c1 = x1 - x0, y1 - y0, z1 - z0
        a2, b2, c2 = x2 - x0, y2 - y0, z2 - z0
        d0 = b1 * c2 - b2 * c1
        d1 = a2 * c1 - a1 * c2
        d2 = a1 * b2 - a2 * b1
        f1x, f2x, f3x, g0x, g1x, g2x = _subexpressions(x0, x1, x2)
        _, f2y, f3y, g0y, g1y, g2y = _subexpressions(y0, y1, y2)
        _, f2z, f3z, g0z, g1z, g2z = _subexpressions(z0, z1, z2)
        out[0] += d0 * f1x
        out[1] += d0 * f2x
        out[2] += d1 * f2y
        out[3] += d2 * f2z
        out[4] += d0 * f3x
        out[5] += d1 * f3y
        out[6] += d2 * f3z
        out[7] += d0 * (y0 * g0x + y1 * g1x + y2 * g2x)
        out[8] += d1 * (z0 * g0y + z1 * g1y + z2 * g2y)
        out[9] += d2 * (x0 * g0z + x1 * g1z + x2 * g2z)


@nb.njit(cache=True, inline="always")
def _subexpressions(w0: float, w1: float, w2: float) -> tuple[float, ...]:
    """Eberly's per-axis subexpressions ``(f1, f2, f3, g0, g1, g2)`` of one triangle."""
    t0 = w0 + w1
    f1 = t0 + w2
    t1 = w0 * w0
    t2 = t1 + w1 * t0
    f2 = t2 + w2 * f1
    f3 = w0 * t1 + w1 * t2 + w2 * f2
    return f1, f2, f3, f2 + w0 * (f1 + w0), f2 + w1 * (f1 + w1), f2 + w2 * (f1 + w2)


@nb.njit(cache=True, inline="always")
def range_areas(
    p: np.ndarray, t: np.ndarray, cut: np.ndarray, r0: int, r1: int, base: int
) -> tuple[float, float]:
    """Total area of the triangles ``t[r0:r1]`` (vertex indices offset by ``base``) with
    ``cut`` false, and of those with it true."""
    ext = 0.0
    inner = 0.0
    for r in range(r0, r1):
        area = triangle_area(p, base + t[r, 0], base + t[r, 1], base + t[r, 2])
        if cut[r]:
            inner += area
        else:
            ext += area
    return ext, inner


@nb.njit(cache=True, inline="always")
def triangle_area(p: np.ndarray, i0: int, i1: int, i2: int) -> float:
    """Area of the triangle of points ``p[i0]``, ``p[i1]``, ``p[i2]``."""
    a0, a1, a2 = p[i1, 0] - p[i0, 0], p[i1, 1] - p[i0, 1], p[i1, 2] - p[i0, 2]
    b0, b1, b2 = p[i2, 0] - p[i0, 0], p[i2, 1] - p[i0, 1], p[i2, 2] - p[i0, 2]
    x = a1 * b2 - a2 * b1
    y = a2 * b0 - a0 * b2
    z = a0 * b1 - a1 * b0
    return float(0.5 * np.sqrt(x * x + y * y + z * z))


@nb.njit(cache=True)
def support_box(pts: np.ndarray, dirs: np.ndarray) -> Any:
    """``(support, lo, hi)``: the largest ``pts · d`` for every direction ``d`` and the
    bounding box of ``pts``, in one pass."""
    k = dirs.shape[0]
    sup = np.full(k, -np.inf)
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for i in range(pts.shape[0]):
        x, y, z = pts[i, 0], pts[i, 1], pts[i, 2]
        lo[0] = min(lo[0], x)
        lo[1] = min(lo[1], y)
        lo[2] = min(lo[2], z)
        hi[0] = max(hi[0], x)
        hi[1] = max(hi[1], y)
        hi[2] = max(hi[2], z)
        for j in range(k):
            s = x * dirs[j, 0] + y * dirs[j, 1] + z * dirs[j, 2]
            if s > sup[j]:
                sup[j] = s
    return sup, lo, hi


@nb.njit(cache=True)
def piece_sums(
    p: np.ndarray,
    t: np.ndarray,
    cut: np.ndarray,
    voff: np.ndarray,
    toff: np.ndarray,
    dirs: np.ndarray,
) -> Any:
    """For every piece ``i`` (vertices ``p[voff[i]:voff[i + 1]]``, triangles
    ``t[toff[i]:toff[i + 1]]`` indexing its own vertices): ``(integrals, ref, areas,
    support, size)``: the ten polyhedral integrals about its bounding-box centre ``ref``,
    the exterior and cut areas, the support along ``dirs`` and the box's largest side."""
    k = voff.shape[0] - 1
    nd = dirs.shape[0]
    h = nd // 2
    paired = nd % 2 == 0
    for j in range(h):
        for d in range(3):
            if dirs[h + j, d] != -dirs[j, d]:
                paired = False
    integ = np.zeros((k, 10))
    ref = np.zeros((k, 3))
    areas = np.zeros((k, 2))
    support = np.full((k, nd), -np.inf)
    size = np.zeros(k)
    c = np.zeros(3)
    for i in range(k):
        lo0, lo1, lo2 = np.inf, np.inf, np.inf
        hi0, hi1, hi2 = -np.inf, -np.inf, -np.inf
        for v in range(voff[i], voff[i + 1]):
            x, y, z = p[v, 0], p[v, 1], p[v, 2]
            lo0, lo1, lo2 = min(lo0, x), min(lo1, y), min(lo2, z)
            hi0, hi1, hi2 = max(hi0, x), max(hi1, y), max(hi2, z)
            if paired:  # dirs[h + j] == -dirs[j]: one dot product serves both
                for j in range(h):
                    s = x * dirs[j, 0] + y * dirs[j, 1] + z * dirs[j, 2]
                    if s > support[i, j]:
                        support[i, j] = s
                    if -s > support[i, h + j]:
                        support[i, h + j] = -s
            else:
                for j in range(nd):
                    s = x * dirs[j, 0] + y * dirs[j, 1] + z * dirs[j, 2]
                    if s > support[i, j]:
                        support[i, j] = s
        c[0], c[1], c[2] = 0.5 * (lo0 + hi0), 0.5 * (lo1 + hi1), 0.5 * (lo2 + hi2)
        ref[i, 0], ref[i, 1], ref[i, 2] = c[0], c[1], c[2]
        size[i] = max(hi0 - lo0, hi1 - lo1, hi2 - lo2)
        accumulate_integrals(integ[i], p, t, toff[i], toff[i + 1], voff[i], c)
        ext, inner = range_areas(p, t, cut, toff[i], toff[i + 1], voff[i])
        areas[i, 0] = ext
        areas[i, 1] = inner
    return integ, ref, areas, support, size
