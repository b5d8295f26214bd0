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
    dirs: np.ndarray,
    support: np.ndarray,
    tol: float,
    triples: np.ndarray,
    inverse: np.ndarray,
    first: np.ndarray,
) -> Any:
    """``(vertices, triangles)`` of ``{x : dirs @ x <= support}`` (bounded), triangles
    outward; every vertex is a solution of three planes inside all the others
    (``triples``/``inverse``/``first``: the corner candidates of ``dirs``, see
    :func:`kdop_corners`)."""
    cap = 4096
    pts = np.empty((cap, 3))
    tris = np.empty((8 * cap + 8, 3), dtype=np.int32)
    index = np.empty((2, cap), dtype=np.int64)
    ang = np.empty(cap)
    lim = np.empty(dirs.shape[0])
    npts, nt = _kdop_into(dirs, support, tol, triples, inverse, first, pts, tris, index, ang, lim)
    return pts[:npts].copy(), tris[:nt].copy()


@nb.njit(cache=True, nogil=True)
def kdop_many(
    dirs: np.ndarray,
    support: np.ndarray,
    tol: np.ndarray,
    use: np.ndarray,
    triples: np.ndarray,
    inverse: np.ndarray,
    first: np.ndarray,
) -> Any:
    """:func:`kdop` of every row ``i`` of ``support`` (tolerance ``tol[i]``) with
    ``use[i]`` true, in one call: ``(vertices, triangles, voff, toff)``, piece ``i``'s
    vertices ``vertices[voff[i]:voff[i + 1]]`` and triangles (indexing them)
    ``triangles[toff[i]:toff[i + 1]]``; nothing for a row with ``use[i]`` false."""
    k = support.shape[0]
    cap = 4096
    pts = np.empty((cap, 3))
    tris = np.empty((8 * cap + 8, 3), dtype=np.int32)
    index = np.empty((2, cap), dtype=np.int64)
    ang = np.empty(cap)
    lim = np.empty(dirs.shape[0])
    voff = np.zeros(k + 1, dtype=np.int64)
    toff = np.zeros(k + 1, dtype=np.int64)
    verts = np.empty((64 * k + 64, 3))
    faces = np.empty((128 * k + 128, 3), dtype=np.int32)
    nv = 0
    nf = 0
    for i in range(k):
        if use[i]:
            npts, nt = _kdop_into(
                dirs, support[i], tol[i], triples, inverse, first, pts, tris, index, ang, lim
            )
            if nv + npts > verts.shape[0]:
                grown = np.empty((2 * (nv + npts), 3))
                grown[:nv] = verts[:nv]
                verts = grown
            if nf + nt > faces.shape[0]:
                grown_f = np.empty((2 * (nf + nt), 3), dtype=np.int32)
                grown_f[:nf] = faces[:nf]
                faces = grown_f
            verts[nv : nv + npts] = pts[:npts]
            faces[nf : nf + nt] = tris[:nt]
            nv += npts
            nf += nt
        voff[i + 1] = nv
        toff[i + 1] = nf
    return verts[:nv], faces[:nf], voff, toff


@nb.njit(cache=True)
def _kdop_into(
    dirs: np.ndarray,
    support: np.ndarray,
    tol: float,
    triples: np.ndarray,
    inverse: np.ndarray,
    first: np.ndarray,
    pts: np.ndarray,
    tris: np.ndarray,
    index: np.ndarray,
    ang: np.ndarray,
    lim: np.ndarray,
) -> tuple[int, int]:
    """The k-DOP of :func:`kdop` written to ``pts`` (its capacity: the most vertices
    kept) and ``tris``; returns their counts. ``index`` (two rows), ``ang`` (``pts``'
    capacity) and ``lim`` (one per direction) are work space."""
    m = dirs.shape[0]
    cap = pts.shape[0]
    for q in range(m):
        lim[q] = support[q] + tol
    npts = 0
    last = 0
    for t in range(triples.shape[0]):
        si, sj, sk = support[triples[t, 0]], support[triples[t, 1]], support[triples[t, 2]]
        inv = inverse[t]
        x = inv[0, 0] * si + inv[0, 1] * sj + inv[0, 2] * sk
        y = inv[1, 0] * si + inv[1, 1] * sj + inv[1, 2] * sk
        z = inv[2, 0] * si + inv[2, 1] * sj + inv[2, 2] * sk
        # the plane likeliest to cut a candidate off: the direction deepest inside the
        # cone of its three (precomputed), then the one that cut off the last candidate
        q = first[t]
        if dirs[q, 0] * x + dirs[q, 1] * y + dirs[q, 2] * z > lim[q]:
            continue
        q = last
        if dirs[q, 0] * x + dirs[q, 1] * y + dirs[q, 2] * z > lim[q]:
            continue
        ok = True
        for q in range(m):
            if dirs[q, 0] * x + dirs[q, 1] * y + dirs[q, 2] * z > lim[q]:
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
    tcap = min(8 * npts + 8, tris.shape[0])
    nt = 0
    on = index[0]
    order = index[1]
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
            o = on[r]
            cx += pts[o, 0]
            cy += pts[o, 1]
            cz += pts[o, 2]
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
            o = on[r]
            dx = pts[o, 0] - cx
            dy = pts[o, 1] - cy
            dz = pts[o, 2] - cz
            ang[r] = np.arctan2(dx * v0 + dy * v1 + dz * v2, dx * u0 + dy * u1 + dz * u2)
        _argsort_small(ang, cnt, order)
        for r in range(1, cnt - 1):
            if nt >= tcap:
                break
            tris[nt, 0] = on[order[0]]
            tris[nt, 1] = on[order[r]]
            tris[nt, 2] = on[order[r + 1]]
            nt += 1
    return npts, nt


@nb.njit(cache=True, inline="always")
def _lt(a: float, b: float) -> bool:
    """numba's float order of ``np.argsort`` (NaN last)."""
    return a < b or (np.isnan(b) and not np.isnan(a))


@nb.njit(cache=True)
def _argsort_small(a: np.ndarray, n: int, out: np.ndarray) -> None:
    """``out[:n] = np.argsort(a[:n])`` exactly as numba's quicksort orders it (its
    insertion sort up to 15 items; numba's own argsort beyond), without allocating."""
    if n > 15:
        r = np.argsort(a[:n])
        for i in range(n):
            out[i] = r[i]
        return
    for i in range(n):
        out[i] = i
    for i in range(1, n):
        k = out[i]
        v = a[k]
        j = i
        while j > 0 and _lt(v, a[out[j - 1]]):
            out[j] = out[j - 1]
            j -= 1
        out[j] = k


@nb.njit(cache=True)
def polyhedral_integrals(p: np.ndarray, t: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Eberly's ten polyhedral integrals (1, x, y, z, x², y², z², xy, yz, zx; not yet
    scaled) of a closed mesh, about ``ref``."""
    out = np.zeros(12)
    work = np.empty(_WORK)
    range_sums(out, p, t, np.zeros(t.shape[0], dtype=np.bool_), 0, t.shape[0], 0, ref, work)
    return out[:10].copy()


# triangles per block of :func:`range_sums`; its work space holds 20 rows of a block
_CHUNK = 256
_WORK = 20 * _CHUNK


@nb.njit(cache=True)
def range_sums(
    out: np.ndarray,
    p: np.ndarray,
    t: np.ndarray,
    cut: np.ndarray,
    r0: int,
    r1: int,
    base: int,
    ref: np.ndarray,
    work: np.ndarray,
) -> None:
    """``out[:10]``: Eberly's integrals of triangles ``t[r0:r1]`` (vertex indices
    offset by ``base``) about ``ref``; ``out[10]``, ``out[11]``: the total area of those
    with ``cut`` false and true. ``work``: ``_WORK`` floats of work space.

    Block by block: the corners gathered, every triangle's terms in a loop the compiler
    vectorises (plain IEEE arithmetic, the same in every lane), then summed in triangle
    order, so the sums are those of a one-triangle-at-a-time loop, bit for bit."""
    c0, c1, c2 = ref[0], ref[1], ref[2]
    s0 = s1 = s2 = s3 = s4 = s5 = s6 = s7 = s8 = s9 = 0.0
    ext = 0.0
    inner = 0.0
    for b0 in range(r0, r1, _CHUNK):
        n = min(_CHUNK, r1 - b0)
        for c in range(n):
            r = b0 + c
            i0, i1, i2 = base + t[r, 0], base + t[r, 1], base + t[r, 2]
            work[c] = p[i0, 0]
            work[_CHUNK + c] = p[i0, 1]
            work[2 * _CHUNK + c] = p[i0, 2]
            work[3 * _CHUNK + c] = p[i1, 0]
            work[4 * _CHUNK + c] = p[i1, 1]
            work[5 * _CHUNK + c] = p[i1, 2]
            work[6 * _CHUNK + c] = p[i2, 0]
            work[7 * _CHUNK + c] = p[i2, 1]
            work[8 * _CHUNK + c] = p[i2, 2]
        _block_terms(work, n, c0, c1, c2)
        for c in range(n):
            s0 += work[9 * _CHUNK + c]
            s1 += work[10 * _CHUNK + c]
            s2 += work[11 * _CHUNK + c]
            s3 += work[12 * _CHUNK + c]
            s4 += work[13 * _CHUNK + c]
            s5 += work[14 * _CHUNK + c]
            s6 += work[15 * _CHUNK + c]
            s7 += work[16 * _CHUNK + c]
            s8 += work[17 * _CHUNK + c]
            s9 += work[18 * _CHUNK + c]
            if cut[b0 + c]:
                inner += work[19 * _CHUNK + c]
            else:
                ext += work[19 * _CHUNK + c]
    out[0], out[1], out[2], out[3], out[4] = s0, s1, s2, s3, s4
    out[5], out[6], out[7], out[8], out[9] = s5, s6, s7, s8, s9
    out[10], out[11] = ext, inner


@nb.njit(cache=True)
def _block_terms(w: np.ndarray, n: int, c0: float, c1: float, c2: float) -> None:
    """Rows 9..18 of ``w``: the ten integral terms of the ``n`` triangles whose corners
    are in rows 0..8 (x, y, z of the first, second, third), about ``(c0, c1, c2)``;
    row 19: their areas (as :func:`triangle_area`). Fixed row offsets, so that the
    compiler sees the rows apart and vectorises the loop."""
    for c in range(n):
        px0, py0, pz0 = w[c], w[_CHUNK + c], w[2 * _CHUNK + c]
        px1, py1, pz1 = w[3 * _CHUNK + c], w[4 * _CHUNK + c], w[5 * _CHUNK + c]
        px2, py2, pz2 = w[6 * _CHUNK + c], w[7 * _CHUNK + c], w[8 * _CHUNK + c]
        ea0, ea1, ea2 = px1 - px0, py1 - py0, pz1 - pz0
        eb0, eb1, eb2 = px2 - px0, py2 - py0, pz2 - pz0
        nx = ea1 * eb2 - ea2 * eb1
        ny = ea2 * eb0 - ea0 * eb2
        nz = ea0 * eb1 - ea1 * eb0
        w[19 * _CHUNK + c] = 0.5 * np.sqrt(nx * nx + ny * ny + nz * nz)
        x0, y0, z0 = px0 - c0, py0 - c1, pz0 - c2
        x1, y1, z1 = px1 - c0, py1 - c1, pz1 - c2
        x2, y2, z2 = px2 - c0, py2 - c1, pz2 - c2
        a1, b1, e1 = x1 - x0, y1 - y0, z1 - z0
        a2, b2, e2 = x2 - x0, y2 - y0, z2 - z0
        d0 = b1 * e2 - b2 * e1
        d1 = a2 * e1 - a1 * e2
        d2 = a1 * b2 - a2 * b1
        f1x, f2x, f3x, g0x, g1x, g2x = _subexpressions(x0, x1, x2)
        _, f2y, f3y, g0y, g1y, g2y = _subexpressions(y0, y1, y2)
        _, f2z, f3z, g0z, g1z, g2z = _subexpressions(z0, z1, z2)
        w[9 * _CHUNK + c] = d0 * f1x
        w[10 * _CHUNK + c] = d0 * f2x
        w[11 * _CHUNK + c] = d1 * f2y
        w[12 * _CHUNK + c] = d2 * f2z
        w[13 * _CHUNK + c] = d0 * f3x
        w[14 * _CHUNK + c] = d1 * f3y
        w[15 * _CHUNK + c] = d2 * f3z
        w[16 * _CHUNK + c] = d0 * (y0 * g0x + y1 * g1x + y2 * g2x)
        w[17 * _CHUNK + c] = d1 * (z0 * g0y + z1 * g1y + z2 * g2y)
        w[18 * _CHUNK + c] = d2 * (x0 * g0z + x1 * g1z + x2 * g2z)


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
def triangle_area(p: np.ndarray, i0: int, i1: int, i2: int) -> float:
    """Area of the triangle of points ``p[i0]``, ``p[i1]``, ``p[i2]``."""
    x, y, z = edge_cross(p, i0, i1, i2)
    return float(0.5 * np.sqrt(x * x + y * y + z * z))


@nb.njit(cache=True, inline="always")
def edge_cross(p: np.ndarray, i0: int, i1: int, i2: int) -> tuple[float, float, float]:
    """``(p[i1] - p[i0]) × (p[i2] - p[i0])`` (the products and differences of
    ``np.cross``)."""
    a0, a1, a2 = p[i1, 0] - p[i0, 0], p[i1, 1] - p[i0, 1], p[i1, 2] - p[i0, 2]
    b0, b1, b2 = p[i2, 0] - p[i0, 0], p[i2, 1] - p[i0, 1], p[i2, 2] - p[i0, 2]
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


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


# lanes of the support loop of :func:`piece_sums` (at least the most directions, 26)
_LANES = 32


@nb.njit(cache=True, nogil=True)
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
    the exterior and cut areas, the support along ``dirs`` (at most ``_LANES``) and the
    box's largest side."""
    k = voff.shape[0] - 1
    nd = dirs.shape[0]
    if nd > _LANES:
        raise ValueError("piece_sums: more directions than lanes")
    h = nd // 2
    paired = nd % 2 == 0
    for j in range(h):
        for d in range(3):
            if dirs[h + j, d] != -dirs[j, d]:
                paired = False
    # paired (dirs[h + j] == -dirs[j]): one dot product serves both, the lower half's
    # support the largest -s; the directions in fixed lanes (zero beyond), so that the
    # per-vertex update of all of them is one vector loop, each lane as the scalar one
    lanes = h if paired else nd
    dx = np.zeros(_LANES)
    dy = np.zeros(_LANES)
    dz = np.zeros(_LANES)
    for j in range(lanes):
        dx[j], dy[j], dz[j] = dirs[j, 0], dirs[j, 1], dirs[j, 2]
    top = np.empty(_LANES)
    bottom = np.empty(_LANES)
    integ = np.zeros((k, 10))
    ref = np.zeros((k, 3))
    areas = np.zeros((k, 2))
    support = np.full((k, nd), -np.inf)
    size = np.zeros(k)
    sums = np.zeros(12)
    work = np.empty(_WORK)
    for i in range(k):
        for j in range(_LANES):
            top[j] = -np.inf
            bottom[j] = -np.inf
        lo0, lo1, lo2 = np.inf, np.inf, np.inf
        hi0, hi1, hi2 = -np.inf, -np.inf, -np.inf
        for v in range(voff[i], voff[i + 1]):
            x, y, z = p[v, 0], p[v, 1], p[v, 2]
            lo0, lo1, lo2 = min(lo0, x), min(lo1, y), min(lo2, z)
            hi0, hi1, hi2 = max(hi0, x), max(hi1, y), max(hi2, z)
            for j in range(_LANES):
                s = x * dx[j] + y * dy[j] + z * dz[j]
                top[j] = s if s > top[j] else top[j]
                bottom[j] = -s if -s > bottom[j] else bottom[j]
        for j in range(lanes):
            support[i, j] = top[j]
        if paired:
            for j in range(h):
                support[i, h + j] = bottom[j]
        ref[i, 0], ref[i, 1], ref[i, 2] = 0.5 * (lo0 + hi0), 0.5 * (lo1 + hi1), 0.5 * (lo2 + hi2)
        size[i] = max(hi0 - lo0, hi1 - lo1, hi2 - lo2)
        range_sums(sums, p, t, cut, toff[i], toff[i + 1], voff[i], ref[i], work)
        for j in range(10):
            integ[i, j] = sums[j]
        areas[i, 0] = sums[10]
        areas[i, 1] = sums[11]
    return integ, ref, areas, support, size


@nb.njit(cache=True, nogil=True)
def mass_many(
    raw: np.ndarray, ref: np.ndarray, mult: np.ndarray, density: float, two: float
) -> Any:
    """``(volume, center_of_mass, inertia)`` of every row of ``raw`` (unscaled integrals
    about ``ref``, scaled by ``mult``), operation for operation as ``from_integrals``:
    squares as ``pow(x, two)`` (``two`` = 2.0, passed at run time so that the compiler
    keeps libm's pow, which NumPy's scalar ``x ** 2`` calls), and for a piece without
    positive volume its ``ref`` and zero inertia."""
    k = raw.shape[0]
    vol = np.empty(k)
    com = np.empty((k, 3))
    inertia = np.zeros((k, 3, 3))
    for i in range(k):
        v = raw[i, 0] * mult[0]
        vol[i] = v
        if not v > 0:
            com[i, 0], com[i, 1], com[i, 2] = ref[i, 0], ref[i, 1], ref[i, 2]
            continue
        c0 = raw[i, 1] * mult[1] / v
        c1 = raw[i, 2] * mult[2] / v
        c2 = raw[i, 3] * mult[3] / v
        i4, i5, i6 = raw[i, 4] * mult[4], raw[i, 5] * mult[5], raw[i, 6] * mult[6]
        i7, i8, i9 = raw[i, 7] * mult[7], raw[i, 8] * mult[8], raw[i, 9] * mult[9]
        q0, q1, q2 = c0**two, c1**two, c2**two
        ixx = i5 + i6 - v * (q1 + q2)
        iyy = i4 + i6 - v * (q2 + q0)
        izz = i4 + i5 - v * (q0 + q1)
        ixy = -(i7 - v * c0 * c1)
        iyz = -(i8 - v * c1 * c2)
        ixz = -(i9 - v * c2 * c0)
        t = inertia[i]
        t[0, 0], t[0, 1], t[0, 2] = density * ixx, density * ixy, density * ixz
        t[1, 0], t[1, 1], t[1, 2] = density * ixy, density * iyy, density * iyz
        t[2, 0], t[2, 1], t[2, 2] = density * ixz, density * iyz, density * izz
        com[i, 0], com[i, 1], com[i, 2] = c0 + ref[i, 0], c1 + ref[i, 1], c2 + ref[i, 2]
    return vol, com, inertia


@nb.njit(cache=True)
def hull_normals(points: np.ndarray, simplices: np.ndarray) -> np.ndarray:
    """``np.cross(b - a, c - a)`` of every triangle ``(a, b, c)`` of ``simplices``
    (the same products and differences as NumPy's)."""
    n = np.empty((simplices.shape[0], 3))
    for r in range(simplices.shape[0]):
        n[r, 0], n[r, 1], n[r, 2] = edge_cross(
            points, simplices[r, 0], simplices[r, 1], simplices[r, 2]
        )
    return n


@nb.njit(cache=True)
def hull_arrays(points: np.ndarray, simplices: np.ndarray, flip: np.ndarray) -> Any:
    """``(vertices, triangles)``: the points ``simplices`` use (in index order) and the
    simplices re-indexed to them, reversed where ``flip``."""
    n = points.shape[0]
    seen = np.zeros(n, dtype=np.bool_)
    for r in range(simplices.shape[0]):
        for c in range(3):
            seen[simplices[r, c]] = True
    remap = np.full(n, -1, dtype=np.int64)
    count = 0
    for i in range(n):
        if seen[i]:
            remap[i] = count
            count += 1
    verts = np.empty((count, 3))
    for i in range(n):
        if seen[i]:
            verts[remap[i], 0] = points[i, 0]
            verts[remap[i], 1] = points[i, 1]
            verts[remap[i], 2] = points[i, 2]
    tris = np.empty((simplices.shape[0], 3), dtype=np.int32)
    for r in range(simplices.shape[0]):
        for c in range(3):
            tris[r, c] = remap[simplices[r, 2 - c if flip[r] else c]]
    return verts, tris
