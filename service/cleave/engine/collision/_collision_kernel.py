"""Numba kernels of the compound collision shapes (see :mod:`cleave.engine.collision.shapes`).

A *slot* is one candidate shape of a fragment: a hull of the source's decomposition,
within one of the fragment's regions. Per fragment, every triangle is paired with the
slots it may reach; per slot, the triangles' parts inside the slot (whole, or clipped by
its planes) and its extra points (vertices of the slot's polytope inside the fragment)
are gathered, and their exact convex hull is the shape — reduced to the vertex budget by
dropping all but its largest faces' planes when it has more vertices.
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np

from cleave_geometry import _clip_kernel as clipk
from cleave_geometry import _hull_kernel as hullk
from cleave_geometry.buffers import grow

#: Region kinds: the fragment's own cell (or a cell whose tiny island it absorbed), an
#: unbroken cell or a piece of the outside of the pattern region (remainder parts, only
#: for hulls a broken cell may touch), and the whole space (remainder parts, only for
#: hulls no broken cell touches).
OWN = 0
SPLIT = 1
WHOLE = 2

#: The farthest points along the guide directions are looked for among about this many
#: of a shape's points (every k-th): they only choose the planes; every point then sets
#: how far each plane is pushed out.
GUIDE_POINTS = 256
#: A fragment whose guide hull exceeds the single-shape limit by more than this fraction
#: skips the single shape (which holds that hull, up to slivers of the ``eps`` clip).
GUIDE_MARGIN = 1e-6


@nb.njit(cache=True, nogil=True)
def _separated(
    p: np.ndarray, a: int, b: int, c: int, planes: np.ndarray, k0: int, k1: int, eps: float
) -> bool:
    """Whether one of the planes ``k0..k1`` has the triangle's three vertices outside."""
    for k in range(k0, k1):
        nx, ny, nz, d = planes[k, 0], planes[k, 1], planes[k, 2], planes[k, 3]
        if p[a, 0] * nx + p[a, 1] * ny + p[a, 2] * nz - d <= eps:
            continue
        if p[b, 0] * nx + p[b, 1] * ny + p[b, 2] * nz - d <= eps:
            continue
        if p[c, 0] * nx + p[c, 1] * ny + p[c, 2] * nz - d > eps:
            return True
    return False


@nb.njit(cache=True, nogil=True)
def _inside(p: np.ndarray, v: int, planes: np.ndarray, k0: int, k1: int, eps: float) -> bool:
    """Whether point ``v`` is within ``eps`` of the inner side of planes ``k0..k1``."""
    for k in range(k0, k1):
        s = p[v, 0] * planes[k, 0] + p[v, 1] * planes[k, 1] + p[v, 2] * planes[k, 2]
        if s - planes[k, 3] > eps:
            return False
    return True


@nb.njit(cache=True, nogil=True)
def _box_misses(
    p: np.ndarray, a: int, b: int, c: int, lo: np.ndarray, hi: np.ndarray, j: int, eps: float
) -> bool:
    """Whether the triangle's bounding box misses box ``j`` of ``lo``/``hi`` (padded)."""
    for k in range(3):
        tlo = min(p[a, k], p[b, k], p[c, k])
        thi = max(p[a, k], p[b, k], p[c, k])
        if thi < lo[j, k] - eps or tlo > hi[j, k] + eps:
            return True
    return False


@nb.njit(cache=True, nogil=True)
def triangle_hulls(
    pos: np.ndarray,
    tris: np.ndarray,
    hlo: np.ndarray,
    hhi: np.ndarray,
    hp_off: np.ndarray,
    hp: np.ndarray,
    eps: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per triangle, the hulls it may meet (box overlap, and no hull plane with the
    three vertices outside) and whether it lies inside each: CSR ``(offsets, hulls,
    inside)``."""
    n_tri = tris.shape[0]
    off = np.zeros(n_tri + 1, dtype=np.int64)
    out = np.empty(2 * n_tri + 16, dtype=np.int64)
    ins = np.empty(2 * n_tri + 16, dtype=np.bool_)
    n = 0
    for t in range(n_tri):
        a, b, c = tris[t, 0], tris[t, 1], tris[t, 2]
        for j in range(hlo.shape[0]):
            k0, k1 = hp_off[j], hp_off[j + 1]
            if _box_misses(pos, a, b, c, hlo, hhi, j, eps):
                continue
            if _separated(pos, a, b, c, hp, k0, k1, eps):
                continue
            out = grow(out, n + 1)
            ins = grow(ins, n + 1)
            out[n] = j
            ins[n] = (
                _inside(pos, a, hp, k0, k1, eps)
                and _inside(pos, b, hp, k0, k1, eps)
                and _inside(pos, c, hp, k0, k1, eps)
            )
            n += 1
        off[t + 1] = n
    return off, out[:n].copy(), ins[:n].copy()


@nb.njit(cache=True, nogil=True)
def _near_hulls(
    pos: np.ndarray, v0: int, v1: int, hlo: np.ndarray, hhi: np.ndarray, eps: float
) -> np.ndarray:
    """The hulls whose boxes meet the box of vertices ``v0..v1``."""
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for v in range(v0, v1):
        for k in range(3):
            lo[k] = min(lo[k], pos[v, k])
            hi[k] = max(hi[k], pos[v, k])
    out = np.empty(hlo.shape[0], dtype=np.int64)
    n = 0
    for j in range(hlo.shape[0]):
        ok = True
        for k in range(3):
            if hhi[j, k] < lo[k] - eps or hlo[j, k] > hi[k] + eps:
                ok = False
        if ok:
            out[n] = j
            n += 1
    return out[:n].copy()


@nb.njit(cache=True, nogil=True)
def _cut_candidates(
    pos: np.ndarray,
    tris: np.ndarray,
    t: int,
    v0: int,
    near: np.ndarray,
    hlo: np.ndarray,
    hhi: np.ndarray,
    hp_off: np.ndarray,
    hp: np.ndarray,
    vin: np.ndarray,
    eps: float,
    out: np.ndarray,
    out_in: np.ndarray,
    n: int,
) -> int:
    """Append to ``out``/``out_in`` (from ``n``) the near hulls a cut triangle ``t`` may
    meet (box overlap, no hull plane with its three vertices outside) and whether it
    lies inside each; the new count. Vertex-in-hull tests are memoised in ``vin``."""
    for q in range(near.shape[0]):
        j = near[q]
        miss = False
        for k in range(3):
            a, b, c = pos[tris[t, 0], k], pos[tris[t, 1], k], pos[tris[t, 2], k]
            if max(a, b, c) < hlo[j, k] - eps or min(a, b, c) > hhi[j, k] + eps:
                miss = True
        if miss:
            continue
        inside = True
        for corner in range(3):
            v = tris[t, corner]
            known = vin[v - v0, q]
            if known < 0:
                known = 1
                for r in range(hp_off[j], hp_off[j + 1]):
                    if (
                        pos[v, 0] * hp[r, 0] + pos[v, 1] * hp[r, 1] + pos[v, 2] * hp[r, 2]
                        > hp[r, 3] + eps
                    ):
                        known = 0
                        break
                vin[v - v0, q] = known
            inside = inside and known == 1
        if not inside and _separated(
            pos, tris[t, 0], tris[t, 1], tris[t, 2], hp, hp_off[j], hp_off[j + 1], eps
        ):
            continue
        out[n] = j
        out_in[n] = inside
        n += 1
    return n


@nb.njit(cache=True, nogil=True)
def triangle_candidates(
    pos: np.ndarray,
    tris: np.ndarray,
    src: np.ndarray,
    t0: int,
    t1: int,
    v0: int,
    v1: int,
    hs: Any,
    eps: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per triangle ``t0..t1`` of one fragment, the hulls it may meet and whether it
    lies inside each: CSR ``(offsets, hulls, inside)``. A triangle of the source
    (``src`` >= 0) takes its source triangle's (computed once per source); a cut one is
    tested against the hulls near the fragment."""
    tc_off, tc, tc_in, hlo, hhi, hp_off, hp = hs
    near = _near_hulls(pos, v0, v1, hlo, hhi, eps)
    vin = np.full((v1 - v0, near.shape[0]), -1, dtype=np.int8)
    bound = 0
    for t in range(t0, t1):
        s = src[t]
        bound += tc_off[s + 1] - tc_off[s] if s >= 0 else near.shape[0]
    off = np.zeros(t1 - t0 + 1, dtype=np.int64)
    hull = np.empty(bound, dtype=np.int64)
    ins = np.empty(bound, dtype=np.bool_)
    n = 0
    for t in range(t0, t1):
        s = src[t]
        if s >= 0:
            for k in range(tc_off[s], tc_off[s + 1]):
                hull[n] = tc[k]
                ins[n] = tc_in[k]
                n += 1
        else:
            n = _cut_candidates(
                pos, tris, t, v0, near, hlo, hhi, hp_off, hp, vin, eps, hull, ins, n
            )
        off[t - t0 + 1] = n
    return off, hull[:n].copy(), ins[:n].copy()


@nb.njit(cache=True, nogil=True)
def _hull_regions(
    regs: np.ndarray,
    reg: Any,
    hlo: np.ndarray,
    hhi: np.ndarray,
    touched: np.ndarray,
    skip_whole: bool,
    eps: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Per hull, the fragment's remainder regions (local indices) a triangle in it may
    go to: the whole space for a hull no broken cell touches (unless ``skip_whole``),
    else the unbroken cells and outside pieces whose boxes meet the hull's. CSR."""
    rkind, rlo, rhi = reg[0], reg[1], reg[2]
    n_hulls = hlo.shape[0]
    off = np.zeros(n_hulls + 1, dtype=np.int64)
    out = np.empty(n_hulls * regs.shape[0], dtype=np.int64)
    n = 0
    for j in range(n_hulls):
        for rl in range(regs.shape[0]):
            r = regs[rl]
            kind = rkind[r]
            if kind == OWN or (kind == WHOLE and (touched[j] or skip_whole)):
                continue
            if kind == SPLIT:
                if not touched[j]:
                    continue
                miss = False
                for k in range(3):
                    if rhi[r, k] < hlo[j, k] - eps or rlo[r, k] > hhi[j, k] + eps:
                        miss = True
                if miss:
                    continue
            out[n] = rl
            n += 1
        off[j + 1] = n
    return off, out[:n].copy()


@nb.njit(cache=True, nogil=True)
def _region_pairs(
    pos: np.ndarray,
    tris: np.ndarray,
    tcell: np.ndarray,
    t0: int,
    c_off: np.ndarray,
    c_hull: np.ndarray,
    c_in: np.ndarray,
    simple: bool,
    regs: np.ndarray,
    reg: Any,
    touched: np.ndarray,
    hlo: np.ndarray,
    hhi: np.ndarray,
    eps: float,
    skip_whole: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The (slot, triangle, wholly inside) pairs of one fragment (slot ``local_region *
    hulls + hull``): a simple fragment's triangles all go to region 0; otherwise a
    triangle of a cell's island (``tcell`` >= 0) goes to that cell's region, and one of
    the remainder to the remainder regions of :func:`_hull_regions` that may take it."""
    rkind, rlo, rhi, rp_off, rp = reg
    n_hulls = hlo.shape[0]
    n_tri = c_off.shape[0] - 1
    if simple:
        m = c_off[n_tri]
        tri_of = np.empty(m, dtype=np.int64)
        for i in range(n_tri):
            for k in range(c_off[i], c_off[i + 1]):
                tri_of[k] = t0 + i
        return c_hull.copy(), tri_of, c_in.copy()
    hr_off, hr = _hull_regions(regs, reg, hlo, hhi, touched, skip_whole, eps)
    cap = c_off[n_tri] * (1 + hr.shape[0] // max(n_hulls, 1) + 8)
    ps = np.empty(cap, dtype=np.int64)
    pt = np.empty(cap, dtype=np.int64)
    pin = np.empty(cap, dtype=np.bool_)
    n = 0
    for i in range(n_tri):
        t = t0 + i
        a, b, c = tris[t, 0], tris[t, 1], tris[t, 2]
        for k in range(c_off[i], c_off[i + 1]):
            j = c_hull[k]
            if tcell[t] >= 0:
                for rl in range(regs.shape[0]):
                    if regs[rl] == tcell[t]:
                        ps, pt, pin = _room(ps, pt, pin, n)
                        ps[n], pt[n], pin[n] = rl * n_hulls + j, t, c_in[k]
                        n += 1
                        break
                continue
            for q in range(hr_off[j], hr_off[j + 1]):
                rl = hr[q]
                r = regs[rl]
                kind = rkind[r]
                if kind == SPLIT and (
                    _box_misses(pos, a, b, c, rlo, rhi, r, eps)
                    or _separated(pos, a, b, c, rp, rp_off[r], rp_off[r + 1], eps)
                ):
                    continue
                ps, pt, pin = _room(ps, pt, pin, n)
                ps[n], pt[n], pin[n] = rl * n_hulls + j, t, c_in[k] and kind == WHOLE
                n += 1
    return ps[:n].copy(), pt[:n].copy(), pin[:n].copy()


@nb.njit(cache=True, nogil=True)
def _room(
    ps: np.ndarray, pt: np.ndarray, pin: np.ndarray, n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The three pair buffers with room for one more at ``n`` (doubled when full)."""
    if n < ps.shape[0]:
        return ps, pt, pin
    return grow(ps, n + 1), grow(pt, n + 1), grow(pin, n + 1)


@nb.njit(cache=True, nogil=True)
def _clip_polygon(
    poly: np.ndarray, m: int, planes: np.ndarray, k0: int, k1: int, tmp: np.ndarray, eps: float
) -> int:
    """Clip the polygon ``poly[:m]`` by planes ``k0..k1`` (Sutherland–Hodgman, in place,
    ``tmp`` as scratch); the new vertex count."""
    for k in range(k0, k1):
        if m == 0:
            return 0
        nx, ny, nz, d = planes[k, 0], planes[k, 1], planes[k, 2], planes[k, 3]
        out = 0
        for i in range(m):
            j = i + 1 if i + 1 < m else 0
            si = poly[i, 0] * nx + poly[i, 1] * ny + poly[i, 2] * nz - d
            sj = poly[j, 0] * nx + poly[j, 1] * ny + poly[j, 2] * nz - d
            if si <= eps:
                tmp[out, 0], tmp[out, 1], tmp[out, 2] = poly[i, 0], poly[i, 1], poly[i, 2]
                out += 1
            if (si <= eps) != (sj <= eps) and out < tmp.shape[0]:
                t = si / (si - sj)
                for c in range(3):
                    tmp[out, c] = poly[i, c] + t * (poly[j, c] - poly[i, c])
                out += 1
            if out >= tmp.shape[0] - 1:
                break
        for i in range(out):
            poly[i, 0], poly[i, 1], poly[i, 2] = tmp[i, 0], tmp[i, 1], tmp[i, 2]
        m = out
    return m


@nb.njit(cache=True, nogil=True)
def _gather(
    pos: np.ndarray,
    tris: np.ndarray,
    order: np.ndarray,
    p0: int,
    p1: int,
    pt: np.ndarray,
    pin: np.ndarray,
    planes: np.ndarray,
    stamp: np.ndarray,
    v0: int,
    mark: int,
    pts: np.ndarray,
    eps: float,
) -> tuple[np.ndarray, int]:
    """The points of the slot's triangles (pairs ``order[p0:p1]``) inside its planes:
    vertices of triangles wholly inside once each (``stamp``), and the polygons of the
    others clipped by the planes they cross (none at all when one plane has them wholly
    outside)."""
    n = 0
    n_planes = planes.shape[0]
    poly = np.empty((3 + 2 * n_planes + 4, 3))
    tmp = np.empty_like(poly)
    cut = np.empty((n_planes, 4))
    crossing = 0
    for q in range(p0, p1):
        if not pin[order[q]]:
            crossing += 1
    pts = grow(pts, 3 * (p1 - p0) + crossing * poly.shape[0] + 16)
    for q in range(p0, p1):
        e = order[q]
        t = pt[e]
        a, b, c = tris[t, 0], tris[t, 1], tris[t, 2]
        n_cut = 0
        if not pin[e]:
            n_cut = _crossed_planes(pos, a, b, c, planes, eps, cut)
            if n_cut < 0:
                continue
        if n_cut == 0:
            for v in (a, b, c):
                if stamp[v - v0] != mark:
                    stamp[v - v0] = mark
                    pts[n, 0], pts[n, 1], pts[n, 2] = pos[v, 0], pos[v, 1], pos[v, 2]
                    n += 1
            continue
        for k in range(3):
            v = tris[t, k]
            poly[k, 0], poly[k, 1], poly[k, 2] = pos[v, 0], pos[v, 1], pos[v, 2]
        m = _clip_polygon(poly, 3, cut, 0, n_cut, tmp, eps)
        for i in range(m):
            pts[n, 0], pts[n, 1], pts[n, 2] = poly[i, 0], poly[i, 1], poly[i, 2]
            n += 1
    return pts, n


@nb.njit(cache=True, nogil=True)
def _crossed_planes(
    pos: np.ndarray, a: int, b: int, c: int, planes: np.ndarray, eps: float, cut: np.ndarray
) -> int:
    """The planes triangle ``a, b, c`` crosses, into ``cut``: their count, or -1 when
    one plane has the whole triangle outside."""
    n_cut = 0
    for r in range(planes.shape[0]):
        nx, ny, nz, d = planes[r, 0], planes[r, 1], planes[r, 2], planes[r, 3] + eps
        oa = pos[a, 0] * nx + pos[a, 1] * ny + pos[a, 2] * nz > d
        ob = pos[b, 0] * nx + pos[b, 1] * ny + pos[b, 2] * nz > d
        oc = pos[c, 0] * nx + pos[c, 1] * ny + pos[c, 2] * nz > d
        if oa and ob and oc:
            return -1
        if oa or ob or oc:
            for k in range(4):
                cut[n_cut, k] = planes[r, k]
            n_cut += 1
    return n_cut


@nb.njit(cache=True, nogil=True)
def _slot_planes(j: int, r: int, simple: bool, hs: Any, reg: Any, out: np.ndarray) -> np.ndarray:
    """The planes of slot (hull ``j``, region ``r``): the hull's, and the region's unless
    the fragment is simple (its triangles all lie in its cell already)."""
    hp_off, hp = hs[5], hs[6]
    rp_off, rp = reg[3], reg[4]
    nh = hp_off[j + 1] - hp_off[j]
    nr = 0 if simple else rp_off[r + 1] - rp_off[r]
    out = grow(out, nh + nr)
    out[:nh] = hp[hp_off[j] : hp_off[j + 1]]
    if nr:
        out[nh : nh + nr] = rp[rp_off[r] : rp_off[r + 1]]
    return out[: nh + nr].copy()


@nb.njit(cache=True, nogil=True)
def reduce_to_budget(
    verts: np.ndarray, tris: np.ndarray, budget: int, eps: float, buffers: Any
) -> tuple[np.ndarray, np.ndarray]:
    """A convex piece with at most ``budget`` vertices containing ``verts, tris`` (a
    convex piece): itself, or :func:`support_polytope` of its vertices and faces."""
    if verts.shape[0] <= budget:
        return verts, tris
    v, t = support_polytope(verts, verts, tris, budget, eps, buffers, np.zeros((0, 4)))
    return v, t.astype(np.int64)


@nb.njit(cache=True, nogil=True)
def support_polytope(
    pts: np.ndarray,
    hv: np.ndarray,
    ht: np.ndarray,
    budget: int,
    eps: float,
    buffers: Any,
    bounds: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """A polytope of at most ``budget`` vertices containing ``pts``: the planes of the
    largest faces of the convex piece ``hv, ht`` (which approximates their hull), each
    pushed out to the points' support, the points' box, and the planes ``bounds`` (which
    hold the points: the slot's, so the shape never leaves its cell). Fewer faces are
    taken until the budget holds."""
    P, Q, W = buffers
    m = max(0, (budget - 8) // 2)
    planes = _ranked_planes(hv, ht, m)
    for i in range(planes.shape[0]):
        best = -np.inf
        nx, ny, nz = planes[i, 0], planes[i, 1], planes[i, 2]
        for p in range(pts.shape[0]):
            best = max(best, pts[p, 0] * nx + pts[p, 1] * ny + pts[p, 2] * nz)
        planes[i, 3] = best
    lo = np.empty(3)
    hi = np.empty(3)
    for c in range(3):
        lo[c] = pts[:, c].min()
        hi[c] = pts[:, c].max()
    m = planes.shape[0]
    while True:
        nv, nf = clipk.box_into(P, lo, hi)
        status, nv, nf = clipk.clip_all(P, nv, nf, Q, W, planes[:m], eps)
        if status != clipk.EMPTY and bounds.shape[0]:
            status, nv, nf = clipk.clip_all(P, nv, nf, Q, W, bounds, eps)
        v, t = clipk.triangulate(P, nv, nf)
        if v.shape[0] <= budget:
            return v, t
        if m == 0:
            # the box within the bounds is itself over a (tiny) budget: its own largest
            # faces (the bounds it does not take can then be crossed)
            if bounds.shape[0] == 0 or t.shape[0] < 4:
                return v, t
            return support_polytope(v, v, t.astype(np.int64), budget, eps, buffers, bounds[:0])
        m = max(0, m - 2)


@nb.njit(cache=True, nogil=True)
def _ranked_planes(verts: np.ndarray, tris: np.ndarray, m: int) -> np.ndarray:
    """The unit normals of the piece's faces (coplanar triangles add up), the ``m`` of
    largest area first (offsets left 0)."""
    nt = tris.shape[0]
    dirs = np.empty((nt, 3))
    total = np.zeros(nt)
    nd = 0
    for t in range(nt):
        a, b, c = tris[t, 0], tris[t, 1], tris[t, 2]
        ux, uy, uz = verts[b, 0] - verts[a, 0], verts[b, 1] - verts[a, 1], verts[b, 2] - verts[a, 2]
        vx, vy, vz = verts[c, 0] - verts[a, 0], verts[c, 1] - verts[a, 1], verts[c, 2] - verts[a, 2]
        nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
        length = (nx * nx + ny * ny + nz * nz) ** 0.5
        if length == 0.0:
            continue
        nx, ny, nz = nx / length, ny / length, nz / length
        found = -1
        for k in range(nd):
            if dirs[k, 0] * nx + dirs[k, 1] * ny + dirs[k, 2] * nz > 1 - 1e-9:
                found = k
                break
        if found < 0:
            dirs[nd, 0], dirs[nd, 1], dirs[nd, 2] = nx, ny, nz
            total[nd] = 0.5 * length
            nd += 1
        else:
            total[found] += 0.5 * length
    rank = np.argsort(-total[:nd], kind="mergesort")
    k = min(m, nd)
    out = np.zeros((k, 4))
    for i in range(k):
        out[i, 0], out[i, 1], out[i, 2] = dirs[rank[i], 0], dirs[rank[i], 1], dirs[rank[i], 2]
    return out


@nb.njit(cache=True, nogil=True)
def _extremes(pts: np.ndarray, dirs: np.ndarray, stride: int) -> np.ndarray:
    """Of every ``stride``-th point, those farthest along each direction, each once (in
    index order)."""
    take = np.zeros(pts.shape[0], dtype=np.bool_)
    for d in range(dirs.shape[0]):
        dx, dy, dz = dirs[d, 0], dirs[d, 1], dirs[d, 2]
        best = -np.inf
        arg = 0
        for v in range(0, pts.shape[0], stride):
            s = pts[v, 0] * dx + pts[v, 1] * dy + pts[v, 2] * dz
            if s > best:
                best, arg = s, v
        take[arg] = True
    n = 0
    for v in range(pts.shape[0]):
        if take[v]:
            n += 1
    out = np.empty((n, 3))
    n = 0
    for v in range(pts.shape[0]):
        if take[v]:
            out[n, 0], out[n, 1], out[n, 2] = pts[v, 0], pts[v, 1], pts[v, 2]
            n += 1
    return out


@nb.njit(cache=True, nogil=True)
def _by_slot(slot: np.ndarray, n: int, n_slots: int) -> tuple[np.ndarray, np.ndarray]:
    """Counting sort of ``slot[:n]``: ``(order, start)``, slot ``s``'s entries are
    ``order[start[s]:start[s + 1]]`` (in their original order)."""
    start = np.zeros(n_slots + 1, dtype=np.int64)
    for i in range(n):
        start[slot[i] + 1] += 1
    for s in range(n_slots):
        start[s + 1] += start[s]
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        s = slot[i]
        order[fill[s]] = i
        fill[s] += 1
    return order, start


@nb.njit(cache=True, nogil=True)
def _guide(pts: np.ndarray, dirs: np.ndarray, eps: float) -> tuple[np.ndarray, int, np.ndarray]:
    """The guide of a shape of ``pts``: the points farthest along ``dirs`` (all of them
    when few), and the status and outward triangles of their exact hull."""
    n = pts.shape[0]
    sub = pts if n <= 48 else _extremes(pts, dirs, (n + GUIDE_POINTS - 1) // GUIDE_POINTS)
    status, _, tri = hullk.convex_hull(sub, eps)
    return sub, status, tri


@nb.njit(cache=True, nogil=True)
def _shape(
    pts: np.ndarray, bounds: np.ndarray, budget: int, eps: float, buffers: Any, dirs: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """A convex shape of at most ``budget`` vertices containing ``pts`` within the planes
    ``bounds``: the hull of the points farthest along ``dirs`` says which planes bound
    it (its largest faces, pushed out to all points; :func:`support_polytope`). Nothing
    (no triangles) when the points span no volume; when no hull can be made, their box
    clipped by ``bounds``."""
    sub, status, tri = _guide(pts, dirs, eps)
    return _guided_shape(pts, sub, status, tri, bounds, budget, eps, buffers)


@nb.njit(cache=True, nogil=True)
def _guided_shape(
    pts: np.ndarray,
    sub: np.ndarray,
    status: int,
    tri: np.ndarray,
    bounds: np.ndarray,
    budget: int,
    eps: float,
    buffers: Any,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_shape` of ``pts`` from its guide (:func:`_guide`)."""
    if status == hullk.FLAT:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int32)
    if status == hullk.OK:
        return support_polytope(pts, sub, tri, budget, eps, buffers, bounds)
    P, Q, W = buffers
    lo = np.empty(3)
    hi = np.empty(3)
    for c in range(3):
        lo[c] = pts[:, c].min() - eps
        hi[c] = pts[:, c].max() + eps
    nv, nf = clipk.box_into(P, lo, hi)
    status, nv, nf = clipk.clip_all(P, nv, nf, Q, W, bounds, eps)
    v, t = clipk.triangulate(P, nv, nf)
    v2, t2 = reduce_to_budget(v, t.astype(np.int64), budget, eps, buffers)
    return v2, t2.astype(np.int32)


@nb.njit(cache=True, nogil=True)
def _volume(v: np.ndarray, t: np.ndarray) -> float:
    total = 0.0
    for i in range(t.shape[0]):
        a, b, c = v[t[i, 0]], v[t[i, 1]], v[t[i, 2]]
        total += (
            a[0] * (b[1] * c[2] - b[2] * c[1])
            - a[1] * (b[0] * c[2] - b[2] * c[0])
            + a[2] * (b[0] * c[1] - b[1] * c[0])
        )
    return total / 6.0


Acc = tuple[Any, Any, Any, Any, Any, Any, Any, Any]


@nb.njit(cache=True, nogil=True)
def _acc_new() -> Any:
    """An empty shape accumulator: buffers (vertices, triangles, their offsets, fragment,
    volume, slot) and counts ``[vertices, triangles, shapes]``."""
    return (
        np.empty((1024, 3)),
        np.empty((2048, 3), dtype=np.int32),
        np.zeros(65, dtype=np.int64),
        np.zeros(65, dtype=np.int64),
        np.zeros(64, dtype=np.int64),
        np.zeros(64),
        np.zeros(3, dtype=np.int64),
        np.zeros(64, dtype=np.int64),
    )


@nb.njit(cache=True, nogil=True)
def _emit_shape(acc: Any, v: np.ndarray, t: np.ndarray, f: int, slot: int) -> Any:
    """``acc`` with shape ``v, t`` of fragment ``f`` (from ``slot``; -1: its one shape)
    appended (buffers grown)."""
    out_v, out_t, shape_v, shape_t, shape_f, shape_vol, n, shape_s = acc
    nvt, ntt, ns = n[0], n[1], n[2]
    out_v = grow(out_v, nvt + v.shape[0])
    out_t = grow(out_t, ntt + t.shape[0])
    out_v[nvt : nvt + v.shape[0]] = v
    out_t[ntt : ntt + t.shape[0]] = t
    shape_v = grow(shape_v, ns + 2)
    shape_t = grow(shape_t, ns + 2)
    shape_f = grow(shape_f, ns + 1)
    shape_vol = grow(shape_vol, ns + 1)
    shape_s = grow(shape_s, ns + 1)
    shape_s[ns] = slot
    shape_v[ns + 1] = nvt + v.shape[0]
    shape_t[ns + 1] = ntt + t.shape[0]
    shape_f[ns] = f
    shape_vol[ns] = _volume(v, t)
    n[0], n[1], n[2] = nvt + v.shape[0], ntt + t.shape[0], ns + 1
    return out_v, out_t, shape_v, shape_t, shape_f, shape_vol, n, shape_s


@nb.njit(cache=True, nogil=True)
def _acc_result(
    acc: Any,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The accumulated shapes, trimmed."""
    out_v, out_t, shape_v, shape_t, shape_f, shape_vol, n, shape_s = acc
    nvt, ntt, ns = n[0], n[1], n[2]
    return (
        out_v[:nvt].copy(),
        out_t[:ntt].copy(),
        shape_v[: ns + 1].copy(),
        shape_t[: ns + 1].copy(),
        shape_f[:ns].copy(),
        shape_vol[:ns].copy(),
        shape_s[:ns].copy(),
    )


@nb.njit(cache=True, nogil=True)
def fragment_shapes(
    pos: np.ndarray,
    tris: np.ndarray,
    src: np.ndarray,
    tcell: np.ndarray,
    toff: np.ndarray,
    voff: np.ndarray,
    fvol: np.ndarray,
    f0: int,
    f1: int,
    simple: np.ndarray,
    freg_off: np.ndarray,
    freg: np.ndarray,
    reg: Any,
    hs: Any,
    touched: np.ndarray,
    extra: Any,
    budget: int,
    single: float,
    eps: float,
    dirs: np.ndarray,
    skip_whole: bool,
    part: int,
    parts: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The shapes of fragments ``f0..f1``: ``(vertices, triangles, vertex offsets,
    triangle offsets, fragment, volume, slot)`` per shape (triangles index the shape's
    own vertices). A fragment within one cell whose one shape (of all its vertices)
    exceeds it by at most ``single`` keeps that shape (slot -1); any other gets one shape
    per slot it reaches. ``extra``: ``(offsets per fragment, slot, points)`` of the
    slots' extra points; ``dirs``: the directions whose farthest points guide each
    shape; ``skip_whole``: no shapes for the whole-space region (the caller uses the
    hulls). ``part`` of ``parts``: only every ``parts``-th slot that holds points,
    starting at the ``part``-th (1: all; a large fragment is shared by threads so)."""
    n_hulls = hs[3].shape[0]
    rp_off, rp = reg[3], reg[4]
    buffers = (clipk.poly_buffers(), clipk.poly_buffers(), clipk.work_buffers())
    acc = _acc_new()
    ex_off, ex_slot, ex_pts = extra
    planes_buf = np.empty((64, 4))
    pts = np.empty((256, 3))
    for f in range(f0, f1):
        regs = freg[freg_off[f] : freg_off[f + 1]]
        v0, v1 = voff[f], voff[f + 1]
        if simple[f]:
            r = regs[0]
            cell_planes = rp[rp_off[r] : rp_off[r + 1]]
            limit = (1.0 + single) * fvol[f]
            sub, status, tri = _guide(pos[v0:v1], dirs, eps)
            # the shape holds its guide's hull: when that alone exceeds the limit, the
            # fragment is too concave for one shape, whatever the planes make of it
            if status != hullk.OK or _volume(sub, tri) <= limit * (1.0 + GUIDE_MARGIN):
                v, t = _guided_shape(
                    pos[v0:v1], sub, status, tri, cell_planes, budget, eps, buffers
                )
                if t.shape[0] >= 4 and _volume(v, t) <= limit:
                    if part == 0:
                        acc = _emit_shape(acc, v, t, f, -1)
                    continue
        c_off, c_hull, c_in = triangle_candidates(
            pos, tris, src, toff[f], toff[f + 1], v0, v1, hs, eps
        )
        ps, pt, pin = _region_pairs(
            pos,
            tris,
            tcell,
            toff[f],
            c_off,
            c_hull,
            c_in,
            simple[f],
            regs,
            reg,
            touched,
            hs[3],
            hs[4],
            eps,
            skip_whole,
        )
        n_slots = regs.shape[0] * n_hulls
        order, start = _by_slot(ps, ps.shape[0], n_slots)
        e_order, e_start = _by_slot(
            ex_slot[ex_off[f] : ex_off[f + 1]], ex_off[f + 1] - ex_off[f], n_slots
        )
        stamp = np.full(v1 - v0, -1, dtype=np.int64)
        taken = 0
        for s in range(n_slots):
            n_extra = e_start[s + 1] - e_start[s]
            if start[s + 1] == start[s] and n_extra == 0:
                continue
            taken += 1
            if (taken - 1) % parts != part:
                continue
            j, rl = s % n_hulls, s // n_hulls
            planes_buf = _slot_planes(j, regs[rl], simple[f], hs, reg, planes_buf)
            pts, n = _gather(
                pos,
                tris,
                order,
                start[s],
                start[s + 1],
                pt,
                pin,
                planes_buf,
                stamp,
                v0,
                s,
                pts,
                eps,
            )
            pts = grow(pts, n + n_extra)
            for q in range(e_start[s], e_start[s + 1]):
                e = ex_off[f] + e_order[q]
                pts[n, 0], pts[n, 1], pts[n, 2] = ex_pts[e, 0], ex_pts[e, 1], ex_pts[e, 2]
                n += 1
            r = regs[rl]
            v, t = _shape(pts[:n], rp[rp_off[r] : rp_off[r + 1]], budget, eps, buffers, dirs)
            if t.shape[0] >= 4:
                acc = _emit_shape(acc, v, t, f, s)
    return _acc_result(acc)


@nb.njit(cache=True, nogil=True)
def slot_vertices(
    slots: np.ndarray,
    s0: int,
    s1: int,
    cell_of: np.ndarray,
    cell_poly: Any,
    hull_poly: Any,
    rp_off: np.ndarray,
    rp: np.ndarray,
    eps: float,
    out_off: np.ndarray,
) -> np.ndarray:
    """The vertices of ``K`` = region ∩ hull of the slots ``s0..s1`` (rows ``(fragment,
    hull, region)`` of ``slots``), concatenated; slot ``s``'s are rows ``out_off[s] ..
    out_off[s + 1]`` (``out_off[s0]`` is 0). A cell region starts from the cell's
    polytope clipped by the hull's planes, any other from the hull clipped by the
    region's planes."""
    P = clipk.poly_buffers()
    Q = clipk.poly_buffers()
    W = clipk.work_buffers()
    out = np.empty((64 * (s1 - s0) + 64, 3))
    n = 0
    out_off[s0] = 0
    for s in range(s0, s1):
        nv, nf = _region_polytope(
            P, Q, W, slots[s, 2], slots[s, 1], cell_of, cell_poly, hull_poly, rp_off, rp, eps
        )
        if nv > 0:
            used = clipk.used_vertices(P, nv, nf)
            for i in range(nv):
                if used[i] >= 0:
                    out = grow(out, n + 1)
                    out[n] = P[0][i]
                    n += 1
        out_off[s + 1] = n
    return out[:n].copy()


@nb.njit(cache=True, nogil=True)
def _load(
    P: Any,
    verts: np.ndarray,
    v0: int,
    v1: int,
    fs: np.ndarray,
    fv: np.ndarray,
    fp: np.ndarray,
    f0: int,
    f1: int,
) -> tuple[int, int]:
    """A stored polytope (vertices ``v0..v1``, faces ``f0..f1`` with vertex indices
    relative to ``v0``) into buffer ``P``; ``(nv, nf)`` (-1 when it does not fit)."""
    V, FS, FV, FP = P
    nv = v1 - v0
    nf = f1 - f0
    if nv > V.shape[0] or nf >= FS.shape[0] or fs[f1] - fs[f0] > FV.shape[0]:
        return -1, -1
    V[:nv] = verts[v0:v1]
    FS[0] = 0
    w = 0
    for f in range(f0, f1):
        for k in range(fs[f], fs[f + 1]):
            FV[w] = fv[k]
            w += 1
        FS[f - f0 + 1] = w
        FP[f - f0] = fp[f]
    return nv, nf


@nb.njit(cache=True, nogil=True)
def _region_polytope(
    P: Any,
    Q: Any,
    W: Any,
    r: int,
    j: int,
    cell_of: np.ndarray,
    cell_poly: Any,
    hull_poly: Any,
    rp_off: np.ndarray,
    rp: np.ndarray,
    eps: float,
) -> tuple[int, int]:
    """``K`` = region ``r`` ∩ hull ``j`` into ``P``: ``(nv, nf)``, ``(0, 0)`` when empty."""
    cv, cvo, cfs, cfv, cfp, cfo = cell_poly
    hv, hvo, hfs, hfv, hfp, hfo = hull_poly
    c = cell_of[r]
    if c >= 0:
        nv, nf = _load(P, cv, cvo[c], cvo[c + 1], cfs, cfv, cfp, cfo[c], cfo[c + 1])
        planes = hfp[hfo[j] : hfo[j + 1]]
    else:
        nv, nf = _load(P, hv, hvo[j], hvo[j + 1], hfs, hfv, hfp, hfo[j], hfo[j + 1])
        planes = rp[rp_off[r] : rp_off[r + 1]]
    if nv < 0:
        return 0, 0
    status, nv, nf = clipk.clip_all(P, nv, nf, Q, W, planes, eps)
    if status == clipk.EMPTY:
        return 0, 0
    return nv, nf


@nb.njit(cache=True, nogil=True)
def shift_meshes(
    pos: np.ndarray, ref: np.ndarray, tris: np.ndarray, toff: np.ndarray, voff: np.ndarray
) -> None:
    """In place: every vertex less ``ref``, and the triangles ``toff[m]..toff[m + 1]`` of
    each mesh ``m`` moved to index its vertices, from ``voff[m]``."""
    for i in range(pos.shape[0]):
        for k in range(3):
            pos[i, k] = pos[i, k] - ref[k]
    for m in range(toff.shape[0] - 1):
        for t in range(toff[m], toff[m + 1]):
            for k in range(3):
                tris[t, k] = tris[t, k] + voff[m]


@nb.njit(cache=True, nogil=True)
def in_planes_pairs(
    products: np.ndarray, offsets: np.ndarray, groups: np.ndarray, eps: float
) -> tuple[np.ndarray, np.ndarray]:
    """The ``(group, row)`` pairs with ``products[row, k] - offsets[k] <= eps`` for every
    column ``k`` of the group (columns ``groups[g]..groups[g + 1]``), by group then row."""
    rows = products.shape[0]
    out_g = np.empty(rows + 16, dtype=np.int64)
    out_r = np.empty(rows + 16, dtype=np.int64)
    n = 0
    for g in range(groups.shape[0] - 1):
        for i in range(rows):
            inside = True
            for k in range(groups[g], groups[g + 1]):
                if not products[i, k] - offsets[k] <= eps:
                    inside = False
                    break
            if inside:
                out_g = grow(out_g, n + 1)
                out_r = grow(out_r, n + 1)
                out_g[n], out_r[n] = g, i
                n += 1
    return out_g[:n].copy(), out_r[:n].copy()
