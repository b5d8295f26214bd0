"""Numba kernel of the fast cut: every mesh triangle split among the broken cells.

Points are named by symbolic keys so that every piece sharing a point uses the same
vertex (closed fragments by construction), and each key's position is computed once:

* ``(0, v, 0, 0, 0)`` mesh vertex ``v``;
* ``(1, u, v, r, 0)`` mesh edge ``u < v`` on the face plane of row ``r`` (the lower
  cell's row of a shared face), ``(1, u, v, k, 1)`` on region plane ``k``;
* ``(2, t, g0, g1, g2)`` triangle ``t`` on the Voronoi edge of generators ``g0 < g1 < g2``
  (sites ``0..n-1`` and region planes ``n + k``).

Side tests use one plane per face for both of its cells (exactly negated; ties go to the
lower cell index), so neighbouring cells agree on which side of a face a point lies.
This module is private; :mod:`cleave.engine.cut.fast` is its entry point.
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np

from cleave_geometry.buffers import grow

MAXP = 96

Box = tuple[float, float, float, float, float, float]  # lower corner, upper corner


@nb.njit(cache=True, inline="always")
def _side(
    x0: float, x1: float, x2: float, f: int, c: int, g: int, pn: np.ndarray, pd: np.ndarray
) -> tuple[bool, float]:
    """Whether the point is on cell ``c``'s side of its face row ``f`` (towards generator
    ``g``), and the signed plane value. Both cells of a shared face use the same plane
    (exactly negated), ties go to the lower cell index; region planes include the plane."""
    s = pn[f, 0] * x0 + pn[f, 1] * x1 + pn[f, 2] * x2 - pd[f]
    if s < 0.0:
        return True, s
    if s > 0.0:
        return False, s
    return c < g, s


@nb.njit(cache=True)
def _generator(nbl: int, n: int) -> int:
    """The generator a face with neighbour code ``nbl`` is towards: the neighbouring site
    ``nbl``, or for ``nbl < 0`` region plane ``k = -1 - nbl`` as generator ``n + k``."""
    return nbl if nbl >= 0 else n + (-1 - nbl)


@nb.njit(cache=True)
def _outside(
    p: np.ndarray,
    a: int,
    b: int,
    c: int,
    cell: int,
    n: int,
    cfo: np.ndarray,
    fnb: np.ndarray,
    pn: np.ndarray,
    pd: np.ndarray,
) -> bool:
    """Whether one face of ``cell`` has the three vertices ``a, b, c`` outside (so their
    triangle misses the cell: clipping it would leave nothing)."""
    for f in range(cfo[cell], cfo[cell + 1]):
        g = _generator(fnb[f], n)
        if _side(p[a, 0], p[a, 1], p[a, 2], f, cell, g, pn, pd)[0]:
            continue
        if _side(p[b, 0], p[b, 1], p[b, 2], f, cell, g, pn, pd)[0]:
            continue
        if not _side(p[c, 0], p[c, 1], p[c, 2], f, cell, g, pn, pd)[0]:
            return True
    return False


@nb.njit(cache=True)
def _in_cell(
    x0: float,
    x1: float,
    x2: float,
    c: int,
    n: int,
    cfo: np.ndarray,
    fnb: np.ndarray,
    pn: np.ndarray,
    pd: np.ndarray,
) -> bool:
    """Whether the point is on cell ``c``'s side of each of its faces."""
    for f in range(cfo[c], cfo[c + 1]):
        g = _generator(fnb[f], n)
        ins, _ = _side(x0, x1, x2, f, c, g, pn, pd)
        if not ins:
            return False
    return True


@nb.njit(cache=True)
def _in_region(x0: float, x1: float, x2: float, rn: np.ndarray, rd: np.ndarray) -> bool:
    """Whether the point is on the inner side of (or on) every region plane."""
    for k in range(rn.shape[0]):
        if rn[k, 0] * x0 + rn[k, 1] * x1 + rn[k, 2] * x2 - rd[k] > 0.0:
            return False
    return True


@nb.njit(cache=True, nogil=True)
def vertex_labels(
    p: np.ndarray,
    sites: np.ndarray,
    i0: int,
    i1: int,
    rn: np.ndarray,
    rd: np.ndarray,
    cfo: np.ndarray,
    fnb: np.ndarray,
    pn: np.ndarray,
    pd: np.ndarray,
    out: np.ndarray,
) -> None:
    """The cell containing each vertex ``v`` in ``[i0, i1)``, into ``out`` (-1 outside
    the region). Two candidates are tried first (hints only: the plane tests decide, and
    the cells partition the region, so the label does not depend on them): a greedy walk
    over the cells' neighbours towards the nearest site, starting from the previous
    vertex's cell (the source numbers its vertices in spatial order, so each walk is
    short), and the nearest neighbour of where it stops; then every cell. The walk stays
    in this loop: as a compiled call per vertex it costs measurably more."""
    n = cfo.shape[0] - 1
    c = 0
    for v in range(i0, i1):
        x0, x1, x2 = p[v, 0], p[v, 1], p[v, 2]
        second = -1
        if n > 0:
            d0 = sites[c, 0] - x0
            d1 = sites[c, 1] - x1
            d2 = sites[c, 2] - x2
            dc = d0 * d0 + d1 * d1 + d2 * d2
            while True:
                best = c
                dbest = dc
                second = -1
                dsecond = np.inf
                for f in range(cfo[c], cfo[c + 1]):
                    g = fnb[f]
                    if g < 0:
                        continue
                    e0 = sites[g, 0] - x0
                    e1 = sites[g, 1] - x1
                    e2 = sites[g, 2] - x2
                    dg = e0 * e0 + e1 * e1 + e2 * e2
                    if dg < dbest:
                        second = best
                        dsecond = dbest
                        best = g
                        dbest = dg
                    elif dg < dsecond:
                        second = g
                        dsecond = dg
                if best == c:
                    break
                c = best
                dc = dbest
        out[v] = -1
        if n == 0 or not _in_region(x0, x1, x2, rn, rd):
            continue
        if _in_cell(x0, x1, x2, c, n, cfo, fnb, pn, pd):
            out[v] = c
        elif second >= 0 and _in_cell(x0, x1, x2, second, n, cfo, fnb, pn, pd):
            out[v] = second
        else:
            for g in range(n):
                if _in_cell(x0, x1, x2, g, n, cfo, fnb, pn, pd):
                    out[v] = g
                    break


@nb.njit(cache=True)
def _slot(table: np.ndarray, keys: np.ndarray, key: tuple[int, int, int, int, int]) -> np.int64:
    """The slot of ``key`` in the open-addressing ``table`` (of key IDs into ``keys``, -1
    empty): where it is, or the empty slot where it goes."""
    h = np.uint64(0x9E3779B97F4A7C15)
    for q in range(5):
        h = (h ^ np.uint64(key[q])) * np.uint64(0xBF58476D1CE4E5B9)
        h ^= h >> np.uint64(29)
    mask = table.shape[0] - 1
    i = np.int64(h & np.uint64(mask))
    while True:
        kid = table[i]
        if kid < 0:
            return i
        if (
            keys[kid, 0] == key[0]
            and keys[kid, 1] == key[1]
            and keys[kid, 2] == key[2]
            and keys[kid, 3] == key[3]
            and keys[kid, 4] == key[4]
        ):
            return i
        i = (i + 1) & mask


@nb.njit(cache=True)
def _rehash(table: np.ndarray, keys: np.ndarray, first: int, nk: int) -> np.ndarray:
    """A table twice the size holding the key IDs ``first..nk-1``."""
    out = np.full(2 * table.shape[0], -1, dtype=np.int64)
    for kid in range(first, nk):
        key = (keys[kid, 0], keys[kid, 1], keys[kid, 2], keys[kid, 3], keys[kid, 4])
        out[_slot(out, keys, key)] = kid
    return out


@nb.njit(cache=True)
def _row(c: int, g: int, n: int, cfo: np.ndarray, fnb: np.ndarray) -> int:
    """Face row of cell ``c`` towards generator ``g`` (-1 if none)."""
    for f in range(cfo[c], cfo[c + 1]):
        if _generator(fnb[f], n) == g:
            return f
    return -1


@nb.njit(cache=True, inline="always")
def _bin(x: float, lo: float, inv: float, gdim: int) -> int:
    """Grid bin of coordinate ``x`` (clamped; monotone in ``x``)."""
    i = int((x - lo) * inv)
    return min(max(i, 0), gdim - 1)


@nb.njit(cache=True)
def _grid_size(broken: np.ndarray) -> int:
    """Bins per axis: the least with at least two bins per broken cell (at most 24)."""
    nb_ = 0
    for c in range(broken.shape[0]):
        if broken[c]:
            nb_ += 1
    gdim = 1
    while gdim < 24 and gdim * gdim * gdim < 2 * nb_:
        gdim += 1
    return gdim


@nb.njit(cache=True)
def _grid_frame(p: np.ndarray, gdim: int) -> np.ndarray:
    """Rows: the grid's lower corner (the points' box) and bins per unit, per axis (0
    where the box is flat)."""
    grid = np.zeros((2, 3))
    for k in range(3):
        a = np.inf
        b = -np.inf
        for v in range(p.shape[0]):
            a = min(a, p[v, k])
            b = max(b, p[v, k])
        if not b > a:
            a = 0.0 if not np.isfinite(a) else a
            b = a
        grid[0, k] = a
        grid[1, k] = gdim / (b - a) if b > a else 0.0
    return grid


@nb.njit(cache=True)
def _bin_range(box: Box, grid: np.ndarray, gdim: int) -> tuple[int, int, int, int, int, int]:
    """The grid bins of ``box``'s lower and upper corners."""
    return (
        _bin(box[0], grid[0, 0], grid[1, 0], gdim),
        _bin(box[1], grid[0, 1], grid[1, 1], gdim),
        _bin(box[2], grid[0, 2], grid[1, 2], gdim),
        _bin(box[3], grid[0, 0], grid[1, 0], gdim),
        _bin(box[4], grid[0, 1], grid[1, 1], gdim),
        _bin(box[5], grid[0, 2], grid[1, 2], gdim),
    )


@nb.njit(cache=True)
def _box_bins(box: Box, grid: np.ndarray, gdim: int, out: np.ndarray) -> int:
    """The bins that ``box`` covers, into ``out`` (x slowest, z fastest); their number."""
    x0, y0, z0, x1, y1, z1 = _bin_range(box, grid, gdim)
    count = 0
    for bx in range(x0, x1 + 1):
        for by in range(y0, y1 + 1):
            for bz in range(z0, z1 + 1):
                out[count] = (bx * gdim + by) * gdim + bz
                count += 1
    return count


@nb.njit(cache=True)
def _cell_box(lo: np.ndarray, hi: np.ndarray, c: int) -> Box:
    """Cell ``c``'s box."""
    return lo[c, 0], lo[c, 1], lo[c, 2], hi[c, 0], hi[c, 1], hi[c, 2]


@nb.njit(cache=True)
def _disjoint(u: Box, v: Box) -> bool:
    """Whether the boxes ``u`` and ``v`` are apart along some axis."""
    return u[3] < v[0] or u[4] < v[1] or u[5] < v[2] or u[0] > v[3] or u[1] > v[4] or u[2] > v[5]


@nb.njit(cache=True)
def _cell_grid(
    p: np.ndarray, lo: np.ndarray, hi: np.ndarray, broken: np.ndarray
) -> tuple[np.ndarray, int, np.ndarray, np.ndarray]:
    """A uniform grid over the mesh box listing, per bin, the broken cells (ascending)
    whose box covers it: ``(grid, gdim, bin_off, bin_cells)``, ``grid`` rows the grid's
    lower corner and bins per unit. A cell box meeting a triangle box shares a bin with
    it (the bin is monotone in each coordinate)."""
    gdim = _grid_size(broken)
    grid = _grid_frame(p, gdim)
    n_bins = gdim * gdim * gdim
    covered = np.empty(n_bins, dtype=np.int64)
    count = np.zeros(n_bins + 1, dtype=np.int64)
    for c in range(broken.shape[0]):
        if broken[c]:
            for i in range(_box_bins(_cell_box(lo, hi, c), grid, gdim, covered)):
                count[covered[i] + 1] += 1
    for i in range(n_bins):
        count[i + 1] += count[i]
    bin_cells = np.empty(count[n_bins], dtype=np.int64)
    fill = count[:-1].copy()
    for c in range(broken.shape[0]):
        if broken[c]:
            for i in range(_box_bins(_cell_box(lo, hi, c), grid, gdim, covered)):
                bin_cells[fill[covered[i]]] = c
                fill[covered[i]] += 1
    return grid, gdim, count, bin_cells


@nb.njit(cache=True)
def cut_triangles(
    p: np.ndarray,
    tris: np.ndarray,
    labels: np.ndarray,
    pn: np.ndarray,
    pd: np.ndarray,
    crow: np.ndarray,
    rn: np.ndarray,
    rd: np.ndarray,
    cell_face_off: np.ndarray,
    face_nb: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    broken: np.ndarray,
    rlo: np.ndarray,
    rhi: np.ndarray,
) -> tuple[Any, ...]:
    """Split every triangle among the broken cells.

    Returns ``(keys, kpos, s_lab, s_tri, s_key, e_tri, e_cell, e_gen, e_from, e_to,
    crossing, status)``: the key table and positions; surface triangles (label: cell or
    -1 = remainder; source triangle; three key IDs); directed cap-boundary edges (already
    reversed: the cap of cell ``e_cell`` towards generator ``e_gen``) with their source
    triangle; per triangle whether it was split; status 0, or 1 on a buffer overflow.
    """
    n_t = tris.shape[0]
    # only new points (types 1 and 2) are looked up; mesh vertex v has key ID v
    table = np.full(4096, -1, dtype=np.int64)  # open addressing: slot -> key ID
    keys = np.empty((max(16, 2 * p.shape[0]), 5), dtype=np.int64)
    kpos = np.empty((max(16, 2 * p.shape[0]), 3))
    nk = 0
    # mesh vertices first: key id == vertex id
    for v in range(p.shape[0]):
        keys[v, 0] = 0
        keys[v, 1] = v
        keys[v, 2] = 0
        keys[v, 3] = 0
        keys[v, 4] = 0
        kpos[v, 0] = p[v, 0]
        kpos[v, 1] = p[v, 1]
        kpos[v, 2] = p[v, 2]
    nk = p.shape[0]

    cap_s = n_t + 1024
    s_lab = np.empty(cap_s, dtype=np.int64)
    s_tri = np.empty(cap_s, dtype=np.int64)
    s_key = np.empty((cap_s, 3), dtype=np.int64)
    ns = 0
    cap_e = 4096
    e_tri = np.empty(cap_e, dtype=np.int64)
    e_cell = np.empty(cap_e, dtype=np.int64)
    e_gen = np.empty(cap_e, dtype=np.int64)
    e_from = np.empty(cap_e, dtype=np.int64)
    e_to = np.empty(cap_e, dtype=np.int64)
    ne = 0
    crossing = np.zeros(n_t, dtype=np.bool_)

    poly_k = np.empty(MAXP, dtype=np.int64)
    poly_s = np.empty(
        MAXP, dtype=np.int64
    )  # support of edge i->i+1: -1-j mesh edge j, else generator
    poly_in = np.empty(MAXP, dtype=np.bool_)
    poly_v = np.empty(MAXP)
    new_k = np.empty(MAXP, dtype=np.int64)
    new_s = np.empty(MAXP, dtype=np.int64)

    grid, gdim, bin_off, bin_cells = _cell_grid(p, lo, hi, broken)
    mark = np.empty(broken.shape[0], dtype=np.int64)
    cand = np.empty(broken.shape[0], dtype=np.int64)
    cnt = np.zeros(4, dtype=np.int64)
    cnt[0] = nk
    # the length of every face row's plane normal (for the bounding-sphere tests)
    pnn = np.empty(pn.shape[0])
    for f in range(pn.shape[0]):
        pnn[f] = np.sqrt(pn[f, 0] * pn[f, 0] + pn[f, 1] * pn[f, 1] + pn[f, 2] * pn[f, 2])
    while True:
        code = _cut_range(
            p,
            tris,
            labels,
            pn,
            pd,
            crow,
            rn,
            rd,
            cell_face_off,
            face_nb,
            lo,
            hi,
            broken,
            rlo,
            rhi,
            table,
            keys,
            kpos,
            s_lab,
            s_tri,
            s_key,
            e_tri,
            e_cell,
            e_gen,
            e_from,
            e_to,
            crossing,
            poly_k,
            poly_s,
            poly_in,
            poly_v,
            new_k,
            new_s,
            grid,
            gdim,
            bin_off,
            bin_cells,
            mark,
            cand,
            cnt,
            pnn,
        )
        nk, ns, ne = cnt[0], cnt[1], cnt[2]
        if code <= 1:
            break
        # a buffer was full: double it and redo the triangle (its keys are found again)
        if code == 2:
            keys = grow(keys, nk + 1)
            kpos = grow(kpos, nk + 1)
        elif code == 3:
            table = _rehash(table, keys, p.shape[0], nk)
        elif code == 4:
            need = s_lab.shape[0] + 1
            s_lab = grow(s_lab, need)
            s_tri = grow(s_tri, need)
            s_key = grow(s_key, need)
        else:
            need = e_tri.shape[0] + 1
            e_tri = grow(e_tri, need)
            e_cell = grow(e_cell, need)
            e_gen = grow(e_gen, need)
            e_from = grow(e_from, need)
            e_to = grow(e_to, need)
    return (
        keys[:nk],
        kpos[:nk],
        s_lab[:ns],
        s_tri[:ns],
        s_key[:ns],
        e_tri[:ne],
        e_cell[:ne],
        e_gen[:ne],
        e_from[:ne],
        e_to[:ne],
        crossing,
        1 if code == 1 else 0,
    )


@nb.njit(cache=True)
def _pause(cnt: np.ndarray, code: int, t: int, nk: int, ns: int, ne: int) -> int:
    """Leave :func:`_cut_range` at triangle ``t`` (its output rows dropped)."""
    cnt[0] = nk
    cnt[1] = ns
    cnt[2] = ne
    cnt[3] = t
    return code


@nb.njit(cache=True)
def _cut_range(
    p: np.ndarray,
    tris: np.ndarray,
    labels: np.ndarray,
    pn: np.ndarray,
    pd: np.ndarray,
    crow: np.ndarray,
    rn: np.ndarray,
    rd: np.ndarray,
    cell_face_off: np.ndarray,
    face_nb: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    broken: np.ndarray,
    rlo: np.ndarray,
    rhi: np.ndarray,
    table: np.ndarray,
    keys: np.ndarray,
    kpos: np.ndarray,
    s_lab: np.ndarray,
    s_tri: np.ndarray,
    s_key: np.ndarray,
    e_tri: np.ndarray,
    e_cell: np.ndarray,
    e_gen: np.ndarray,
    e_from: np.ndarray,
    e_to: np.ndarray,
    crossing: np.ndarray,
    poly_k: np.ndarray,
    poly_s: np.ndarray,
    poly_in: np.ndarray,
    poly_v: np.ndarray,
    new_k: np.ndarray,
    new_s: np.ndarray,
    grid: np.ndarray,
    gdim: int,
    bin_off: np.ndarray,
    bin_cells: np.ndarray,
    mark: np.ndarray,
    cand: np.ndarray,
    cnt: np.ndarray,
    pnn: np.ndarray,
) -> int:
    """The triangles from ``cnt[3]`` on, into the given buffers (counts ``cnt[0:3]``: keys,
    surface triangles, edges). Returns 0 when done; 1 on a polygon buffer overflow; 2, 3,
    4, 5 when the key, key table, surface or edge buffers are full (``cnt`` then holds the
    counts before the triangle ``cnt[3]`` to redo; its new keys stay)."""
    n = cell_face_off.shape[0] - 1
    n_t = tris.shape[0]
    nk = cnt[0]
    ns = cnt[1]
    ne = cnt[2]
    t0 = cnt[3]
    mark[:] = -1  # a redone triangle meets its cells again
    loc_key = np.empty((64, 5), dtype=np.int64)
    loc_id = np.empty(64, dtype=np.int64)
    for t in range(t0, n_t):
        ns0 = ns
        ne0 = ne
        nloc = 0
        a = tris[t, 0]
        b = tris[t, 1]
        c = tris[t, 2]
        la = labels[a]
        lb = labels[b]
        lc = labels[c]
        tlo0 = min(p[a, 0], p[b, 0], p[c, 0])
        tlo1 = min(p[a, 1], p[b, 1], p[c, 1])
        tlo2 = min(p[a, 2], p[b, 2], p[c, 2])
        thi0 = max(p[a, 0], p[b, 0], p[c, 0])
        thi1 = max(p[a, 1], p[b, 1], p[c, 1])
        thi2 = max(p[a, 2], p[b, 2], p[c, 2])
        whole = -2
        if la == lb and lb == lc:
            if la >= 0:
                whole = la if broken[la] else -1
            elif (
                thi0 < rlo[0]
                or thi1 < rlo[1]
                or thi2 < rlo[2]
                or tlo0 > rhi[0]
                or tlo1 > rhi[1]
                or tlo2 > rhi[2]
            ):
                whole = -1
        if whole == -2:
            # crossing triangle: clip against every broken cell whose box meets it
            any_piece = False
            # a sphere around the triangle (and, growing, every clipped polygon's
            # points): a plane it is clear of leaves the polygon whole or empty
            sx = (p[a, 0] + p[b, 0] + p[c, 0]) / 3.0
            sy = (p[a, 1] + p[b, 1] + p[c, 1]) / 3.0
            sz = (p[a, 2] + p[b, 2] + p[c, 2]) / 3.0
            r2 = 0.0
            for q in (a, b, c):
                dx, dy, dz = p[q, 0] - sx, p[q, 1] - sy, p[q, 2] - sz
                r2 = max(r2, dx * dx + dy * dy + dz * dz)
            s_ext = 1e-12 * (abs(sx) + abs(sy) + abs(sz))
            reach = np.sqrt(r2) * (1.0 + 1e-12) + s_ext  # the sphere's radius, padded
            # the broken cells listed in the grid bins the triangle's box covers
            bx0 = _bin(tlo0, grid[0, 0], grid[1, 0], gdim)
            bx1 = _bin(thi0, grid[0, 0], grid[1, 0], gdim)
            by0 = _bin(tlo1, grid[0, 1], grid[1, 1], gdim)
            by1 = _bin(thi1, grid[0, 1], grid[1, 1], gdim)
            bz0 = _bin(tlo2, grid[0, 2], grid[1, 2], gdim)
            bz1 = _bin(thi2, grid[0, 2], grid[1, 2], gdim)
            nc = 0
            for bx in range(bx0, bx1 + 1):
                for by in range(by0, by1 + 1):
                    for bz in range(bz0, bz1 + 1):
                        bb = (bx * gdim + by) * gdim + bz
                        for j in range(bin_off[bb], bin_off[bb + 1]):
                            cell = bin_cells[j]
                            if mark[cell] != t:
                                mark[cell] = t
                                cand[nc] = cell
                                nc += 1
            # in ascending order, as a scan of all cells would meet them
            for i in range(1, nc):
                x = cand[i]
                j = i - 1
                while j >= 0 and cand[j] > x:
                    cand[j + 1] = cand[j]
                    j -= 1
                cand[j + 1] = x
            for ci in range(nc):
                cell = cand[ci]
                if (
                    hi[cell, 0] < tlo0
                    or hi[cell, 1] < tlo1
                    or hi[cell, 2] < tlo2
                    or lo[cell, 0] > thi0
                    or lo[cell, 1] > thi1
                    or lo[cell, 2] > thi2
                ):
                    continue
                if (
                    cell != la
                    and cell != lb
                    and cell != lc
                    and _outside(p, a, b, c, cell, n, cell_face_off, face_nb, pn, pd)
                ):
                    continue  # rejected before any clipping (no crossing keys made)
                m = 3
                poly_k[0] = a
                poly_k[1] = b
                poly_k[2] = c
                poly_s[0] = -1
                poly_s[1] = -2
                poly_s[2] = -3
                for f in range(cell_face_off[cell], cell_face_off[cell + 1]):
                    sc = pn[f, 0] * sx + pn[f, 1] * sy + pn[f, 2] * sz - pd[f]
                    bound = pnn[f] * reach + 1e-12 * abs(pd[f])
                    if sc + bound < 0.0:
                        continue  # every point strictly inside: the polygon stays
                    if sc - bound > 0.0:
                        m = 0  # every point strictly outside: nothing of it is in the cell
                        break
                    nbl = face_nb[f]
                    g = nbl if nbl >= 0 else n + (-1 - nbl)
                    n_in = 0
                    for i in range(m):
                        k = poly_k[i]
                        ins, val = _side(kpos[k, 0], kpos[k, 1], kpos[k, 2], f, cell, g, pn, pd)
                        poly_in[i] = ins
                        poly_v[i] = val
                        if ins:
                            n_in += 1
                    if n_in == m:
                        continue
                    if n_in == 0:
                        m = 0
                        break
                    mm = 0
                    for i in range(m):
                        j = i + 1 if i + 1 < m else 0
                        ka = poly_k[i]
                        kb = poly_k[j]
                        sup = poly_s[i]
                        if poly_in[i]:
                            new_k[mm] = ka
                            new_s[mm] = sup
                            mm += 1
                        if poly_in[i] != poly_in[j]:
                            # the crossing point's key
                            if sup < 0:
                                jj = -1 - sup
                                u = tris[t, jj]
                                w = tris[t, (jj + 1) % 3]
                                if u > w:
                                    u, w = w, u
                                key = (1, u, w, g - n, 1) if g >= n else (1, u, w, crow[f], 0)
                            else:
                                g0 = cell
                                g1 = sup
                                g2 = g
                                if g0 > g1:
                                    g0, g1 = g1, g0
                                if g1 > g2:
                                    g1, g2 = g2, g1
                                if g0 > g1:
                                    g0, g1 = g1, g0
                                key = (2, t, g0, g1, g2)
                            # this triangle's points met before (both cells of a face
                            # meet them) are known without the table
                            kid = -1
                            for li in range(nloc):
                                if (
                                    loc_key[li, 0] == key[0]
                                    and loc_key[li, 1] == key[1]
                                    and loc_key[li, 2] == key[2]
                                    and loc_key[li, 3] == key[3]
                                    and loc_key[li, 4] == key[4]
                                ):
                                    kid = loc_id[li]
                                    break
                            slot = np.int64(-1)
                            if kid < 0:
                                slot = _slot(table, keys, key)
                                kid = table[slot]
                            if kid < 0:
                                if 2 * (nk - p.shape[0] + 1) > table.shape[0]:
                                    return _pause(cnt, 3, t, nk, ns0, ne0)
                                if nk >= keys.shape[0]:
                                    return _pause(cnt, 2, t, nk, ns0, ne0)
                                kid = nk
                                nk += 1
                                table[slot] = kid
                                for q in range(5):
                                    keys[kid, q] = key[q]
                                x0 = 0.0
                                x1 = 0.0
                                x2 = 0.0
                                if key[0] == 1:
                                    u = key[1]
                                    w = key[2]
                                    r3 = key[3]
                                    if key[4] == 1:
                                        P0, P1, P2, Pd = rn[r3, 0], rn[r3, 1], rn[r3, 2], rd[r3]
                                    else:
                                        P0, P1, P2, Pd = pn[r3, 0], pn[r3, 1], pn[r3, 2], pd[r3]
                                    su = P0 * p[u, 0] + P1 * p[u, 1] + P2 * p[u, 2] - Pd
                                    sw = P0 * p[w, 0] + P1 * p[w, 1] + P2 * p[w, 2] - Pd
                                    tt = su / (su - sw) if su != sw else 0.5
                                    x0 = p[u, 0] + tt * (p[w, 0] - p[u, 0])
                                    x1 = p[u, 1] + tt * (p[w, 1] - p[u, 1])
                                    x2 = p[u, 2] + tt * (p[w, 2] - p[u, 2])
                                else:
                                    # triangle plane ∩ two canonical planes of the triple
                                    e10 = p[b, 0] - p[a, 0]
                                    e11 = p[b, 1] - p[a, 1]
                                    e12 = p[b, 2] - p[a, 2]
                                    e20 = p[c, 0] - p[a, 0]
                                    e21 = p[c, 1] - p[a, 1]
                                    e22 = p[c, 2] - p[a, 2]
                                    tn0 = e11 * e22 - e12 * e21
                                    tn1 = e12 * e20 - e10 * e22
                                    tn2 = e10 * e21 - e11 * e20
                                    td = tn0 * p[a, 0] + tn1 * p[a, 1] + tn2 * p[a, 2]
                                    q0, q1, q2 = key[2], key[3], key[4]
                                    ra = _row(q0, q1, n, cell_face_off, face_nb)
                                    rb = _row(q0, q2, n, cell_face_off, face_nb)
                                    if ra < 0 or rb < 0:
                                        ra = f
                                        rb = f
                                    A0, A1, A2, Ad = pn[ra, 0], pn[ra, 1], pn[ra, 2], pd[ra]
                                    B0, B1, B2, Bd = pn[rb, 0], pn[rb, 1], pn[rb, 2], pd[rb]
                                    det = (
                                        tn0 * (A1 * B2 - A2 * B1)
                                        - tn1 * (A0 * B2 - A2 * B0)
                                        + tn2 * (A0 * B1 - A1 * B0)
                                    )
                                    scale_n = (
                                        (abs(tn0) + abs(tn1) + abs(tn2))
                                        * (abs(A0) + abs(A1) + abs(A2))
                                        * (abs(B0) + abs(B1) + abs(B2))
                                    )
                                    if abs(det) > 1e-12 * scale_n:
                                        x0 = (
                                            td * (A1 * B2 - A2 * B1)
                                            - tn1 * (Ad * B2 - A2 * Bd)
                                            + tn2 * (Ad * B1 - A1 * Bd)
                                        ) / det
                                        x1 = (
                                            tn0 * (Ad * B2 - A2 * Bd)
                                            - td * (A0 * B2 - A2 * B0)
                                            + tn2 * (A0 * Bd - Ad * B0)
                                        ) / det
                                        x2 = (
                                            tn0 * (A1 * Bd - Ad * B1)
                                            - tn1 * (A0 * Bd - Ad * B0)
                                            + td * (A0 * B1 - A1 * B0)
                                        ) / det
                                    else:
                                        va = poly_v[i]
                                        vb = poly_v[j]
                                        tt = va / (va - vb) if va != vb else 0.5
                                        x0 = kpos[ka, 0] + tt * (kpos[kb, 0] - kpos[ka, 0])
                                        x1 = kpos[ka, 1] + tt * (kpos[kb, 1] - kpos[ka, 1])
                                        x2 = kpos[ka, 2] + tt * (kpos[kb, 2] - kpos[ka, 2])
                                kpos[kid, 0] = x0
                                kpos[kid, 1] = x1
                                kpos[kid, 2] = x2
                            if slot >= 0 and nloc < loc_id.shape[0]:
                                for q in range(5):
                                    loc_key[nloc, q] = key[q]
                                loc_id[nloc] = kid
                                nloc += 1
                            if mm >= MAXP - 1:
                                return _pause(cnt, 1, t, nk, ns0, ne0)
                            new_k[mm] = kid
                            new_s[mm] = g if poly_in[i] else sup
                            mm += 1
                            dx = kpos[kid, 0] - sx
                            dy = kpos[kid, 1] - sy
                            dz = kpos[kid, 2] - sz
                            d2 = dx * dx + dy * dy + dz * dz
                            if d2 > r2:
                                r2 = d2
                                reach = np.sqrt(r2) * (1.0 + 1e-12) + s_ext
                    m = mm
                    for i in range(m):
                        poly_k[i] = new_k[i]
                        poly_s[i] = new_s[i]
                    if m < 3:
                        m = 0
                        break
                if m < 3:
                    continue
                any_piece = True
                # fan-triangulate the convex piece
                for i in range(1, m - 1):
                    if ns >= s_lab.shape[0]:
                        return _pause(cnt, 4, t, nk, ns0, ne0)
                    s_lab[ns] = cell
                    s_tri[ns] = t
                    s_key[ns, 0] = poly_k[0]
                    s_key[ns, 1] = poly_k[i]
                    s_key[ns, 2] = poly_k[i + 1]
                    ns += 1
                for i in range(m):
                    if poly_s[i] >= 0:
                        if ne >= e_tri.shape[0]:
                            return _pause(cnt, 5, t, nk, ns0, ne0)
                        j = i + 1 if i + 1 < m else 0
                        e_tri[ne] = t
                        e_cell[ne] = cell
                        e_gen[ne] = poly_s[i]
                        e_from[ne] = poly_k[j]
                        e_to[ne] = poly_k[i]
                        ne += 1
            crossing[t] = True
            if not any_piece:
                crossing[t] = False
                whole = -1
        if whole != -2:
            if ns >= s_lab.shape[0]:
                return _pause(cnt, 4, t, nk, ns0, ne0)
            s_lab[ns] = whole
            s_tri[ns] = t
            s_key[ns, 0] = a
            s_key[ns, 1] = b
            s_key[ns, 2] = c
            ns += 1
    return _pause(cnt, 0, n_t, nk, ns, ne)
