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

A triangle's cut does not depend on the triangles before it (a point one of them made is
the same when made again: a mesh-edge key's position depends on the key alone, and a
Voronoi-edge key names its triangle), so ranges of triangles can be cut on the engine's
threads and joined into exactly the sequential result (:func:`cut_in_parts`): only the
key IDs, given in order of first appearance, need renumbering.

This module is private; :mod:`cleave.engine.cut.fast` is its entry point.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numba as nb
import numpy as np

from cleave.engine._parallel import engine_threads, run_parts, split_even
from cleave_geometry._triangle_kernel import triangle_normal
from cleave_geometry.buffers import grow

MAXP = 96

Box = tuple[float, float, float, float, float, float]  # lower corner, upper corner
Point = tuple[float, float, float]
Key = tuple[int, int, int, int, int]  # a point's symbolic key (see above)
Tri = tuple[int, int, int, int]  # triangle t, its vertices a, b, c
# the bounding sphere of a clipped triangle's points: centre x, y, z, the centre's rounding
# pad, the squared radius, the radius padded
Sphere = tuple[float, float, float, float, float, float]
Mesh = tuple[np.ndarray, np.ndarray, np.ndarray]  # positions, triangles, vertex labels
# face-row planes (normals, offsets, normal lengths), face-row codes, and the planes that cut
# mesh edges (normals, offsets): the face rows', then the region planes
Planes = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
# face offsets per cell, face neighbours, cell boxes (lo, hi), broken flags, region box
Cells = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
Bins = tuple[np.ndarray, int, np.ndarray, np.ndarray]  # see _cell_grid
Store = tuple[np.ndarray, np.ndarray, np.ndarray]  # key table, key rows, key positions
Surface = tuple[np.ndarray, np.ndarray, np.ndarray]  # label, source triangle, key IDs
Edges = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # see cut_in_parts
# polygon keys, edge supports, sides, plane values; the clipped polygon's keys, supports
Poly = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
Local = tuple[np.ndarray, np.ndarray]  # the triangle's points met: keys, key IDs
Candidates = tuple[np.ndarray, np.ndarray]  # per cell the last triangle listing it; cells
Scratch = tuple[Poly, Local, Candidates]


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
def _crossing_key(
    t: int, sup: int, cell: int, g: int, f: int, n: int, tris: np.ndarray, crow: np.ndarray
) -> Key:
    """The key of the point where the polygon edge supported by ``sup`` (-1-j: mesh edge
    ``j`` of triangle ``t``; else a generator) crosses face row ``f`` of ``cell``, towards
    generator ``g``."""
    if sup < 0:
        jj = -1 - sup
        u = tris[t, jj]
        w = tris[t, (jj + 1) % 3]
        if u > w:
            u, w = w, u
        return (1, u, w, g - n, 1) if g >= n else (1, u, w, crow[f], 0)
    g0 = cell
    g1 = sup
    g2 = g
    if g0 > g1:
        g0, g1 = g1, g0
    if g1 > g2:
        g1, g2 = g2, g1
    if g0 > g1:
        g0, g1 = g1, g0
    return (2, t, g0, g1, g2)


@nb.njit(cache=True)
def _local_id(key: Key, loc_key: np.ndarray, loc_id: np.ndarray, nloc: int) -> int:
    """The key ID of ``key`` among the first ``nloc`` points the triangle met (-1 if not
    there)."""
    for li in range(nloc):
        if (
            loc_key[li, 0] == key[0]
            and loc_key[li, 1] == key[1]
            and loc_key[li, 2] == key[2]
            and loc_key[li, 3] == key[3]
            and loc_key[li, 4] == key[4]
        ):
            return int(loc_id[li])
    return -1


@nb.njit(cache=True)
def _add_key(
    key: Key, nk: int, first: int, slot: np.int64, table: np.ndarray, keys: np.ndarray
) -> int:
    """Key ID ``nk`` for the new ``key`` (table ``slot``, row of ``keys``): 0, or 3 / 2
    (nothing written) when the table is half full / the key rows are full."""
    if 2 * (nk - first + 1) > table.shape[0]:
        return 3
    if nk >= keys.shape[0]:
        return 2
    table[slot] = nk
    for q in range(5):
        keys[nk, q] = key[q]
    return 0


@nb.njit(cache=True)
def _remember(
    key: Key, kid: int, slot: np.int64, loc_key: np.ndarray, loc_id: np.ndarray, nloc: int
) -> int:
    """The triangle's point count after remembering ``key`` (found through table
    ``slot``; -1: it was remembered already) while there is room."""
    if slot < 0 or nloc >= loc_id.shape[0]:
        return nloc
    for q in range(5):
        loc_key[nloc, q] = key[q]
    loc_id[nloc] = kid
    return nloc + 1


@nb.njit(cache=True)
def _edge_point(key: Key, nf: int, p: np.ndarray, en: np.ndarray, ed: np.ndarray) -> Point:
    """Where mesh edge ``u, w`` of a ``(1, u, w, row, 0)`` or ``(1, u, w, k, 1)`` key meets
    its plane: row ``row`` or ``nf + k`` of the edge planes ``en, ed`` (the ``nf`` face
    rows' planes, then the region planes)."""
    u = key[1]
    w = key[2]
    r3 = key[3] + nf if key[4] == 1 else key[3]
    P0, P1, P2, Pd = en[r3, 0], en[r3, 1], en[r3, 2], ed[r3]
    su = P0 * p[u, 0] + P1 * p[u, 1] + P2 * p[u, 2] - Pd
    sw = P0 * p[w, 0] + P1 * p[w, 1] + P2 * p[w, 2] - Pd
    tt = su / (su - sw) if su != sw else 0.5
    x0 = p[u, 0] + tt * (p[w, 0] - p[u, 0])
    x1 = p[u, 1] + tt * (p[w, 1] - p[u, 1])
    x2 = p[u, 2] + tt * (p[w, 2] - p[u, 2])
    return x0, x1, x2


@nb.njit(cache=True)
def _triangle_plane(p: np.ndarray, a: int, b: int, c: int) -> tuple[float, float, float, float]:
    """The plane ``tn . x = td`` of triangle ``a, b, c`` (normal not normalised)."""
    tn0, tn1, tn2 = triangle_normal(p, a, b, c)
    td = tn0 * p[a, 0] + tn1 * p[a, 1] + tn2 * p[a, 2]
    return tn0, tn1, tn2, td


@nb.njit(cache=True)
def _triple_point(
    key: Key,
    f: int,
    tri: Tri,
    edge: tuple[int, float, int, float],
    p: np.ndarray,
    kpos: np.ndarray,
    pn: np.ndarray,
    pd: np.ndarray,
    cfo: np.ndarray,
    fnb: np.ndarray,
) -> Point:
    """Where the plane of triangle ``tri`` meets the face planes between the first
    generator of a ``(2, t, g0, g1, g2)`` key and the other two (face row ``f`` for both
    when they are not faces of ``g0``). If the three planes are near parallel: where the
    polygon edge ``edge`` (its ends' key IDs and plane values) crosses face row ``f``."""
    n = cfo.shape[0] - 1
    tn0, tn1, tn2, td = _triangle_plane(p, tri[1], tri[2], tri[3])
    q0, q1, q2 = key[2], key[3], key[4]
    ra = _row(q0, q1, n, cfo, fnb)
    rb = _row(q0, q2, n, cfo, fnb)
    if ra < 0 or rb < 0:
        ra = f
        rb = f
    A0, A1, A2, Ad = pn[ra, 0], pn[ra, 1], pn[ra, 2], pd[ra]
    B0, B1, B2, Bd = pn[rb, 0], pn[rb, 1], pn[rb, 2], pd[rb]
    det = tn0 * (A1 * B2 - A2 * B1) - tn1 * (A0 * B2 - A2 * B0) + tn2 * (A0 * B1 - A1 * B0)
    scale_n = (
        (abs(tn0) + abs(tn1) + abs(tn2))
        * (abs(A0) + abs(A1) + abs(A2))
        * (abs(B0) + abs(B1) + abs(B2))
    )
    if abs(det) > 1e-12 * scale_n:
        x0 = (
            td * (A1 * B2 - A2 * B1) - tn1 * (Ad * B2 - A2 * Bd) + tn2 * (Ad * B1 - A1 * Bd)
        ) / det
        x1 = (
            tn0 * (Ad * B2 - A2 * Bd) - td * (A0 * B2 - A2 * B0) + tn2 * (A0 * Bd - Ad * B0)
        ) / det
        x2 = (
            tn0 * (A1 * Bd - Ad * B1) - tn1 * (A0 * Bd - Ad * B0) + td * (A0 * B1 - A1 * B0)
        ) / det
        return x0, x1, x2
    ka, va, kb, vb = edge
    tt = va / (va - vb) if va != vb else 0.5
    x0 = kpos[ka, 0] + tt * (kpos[kb, 0] - kpos[ka, 0])
    x1 = kpos[ka, 1] + tt * (kpos[kb, 1] - kpos[ka, 1])
    x2 = kpos[ka, 2] + tt * (kpos[kb, 2] - kpos[ka, 2])
    return x0, x1, x2


@nb.njit(cache=True)
def _triangle_box(p: np.ndarray, a: int, b: int, c: int) -> Box:
    """The box of triangle ``a, b, c``."""
    return (
        min(p[a, 0], p[b, 0], p[c, 0]),
        min(p[a, 1], p[b, 1], p[c, 1]),
        min(p[a, 2], p[b, 2], p[c, 2]),
        max(p[a, 0], p[b, 0], p[c, 0]),
        max(p[a, 1], p[b, 1], p[c, 1]),
        max(p[a, 2], p[b, 2], p[c, 2]),
    )


@nb.njit(cache=True)
def _whole_label(box: Box, la: int, lb: int, lc: int, region: Box, broken: np.ndarray) -> int:
    """The label of a triangle that stays whole (its vertices' labels ``la, lb, lc``): its
    cell if broken, else -1 (the remainder); -2 if it has to be clipped."""
    if la != lb or lb != lc:
        return -2
    if la >= 0:
        return la if broken[la] else -1
    return -1 if _disjoint(box, region) else -2


@nb.njit(cache=True)
def _bounding_sphere(p: np.ndarray, a: int, b: int, c: int) -> Sphere:
    """A sphere around triangle ``a, b, c``: its centroid, the centroid's rounding pad,
    the squared radius and the padded radius."""
    sx = (p[a, 0] + p[b, 0] + p[c, 0]) / 3.0
    sy = (p[a, 1] + p[b, 1] + p[c, 1]) / 3.0
    sz = (p[a, 2] + p[b, 2] + p[c, 2]) / 3.0
    r2 = 0.0
    for q in (a, b, c):
        dx, dy, dz = p[q, 0] - sx, p[q, 1] - sy, p[q, 2] - sz
        r2 = max(r2, dx * dx + dy * dy + dz * dz)
    s_ext = 1e-12 * (abs(sx) + abs(sy) + abs(sz))
    reach = np.sqrt(r2) * (1.0 + 1e-12) + s_ext  # the sphere's radius, padded
    return sx, sy, sz, s_ext, r2, reach


@nb.njit(cache=True)
def _widened(sphere: Sphere, kpos: np.ndarray, kid: int) -> Sphere:
    """``sphere`` grown (about the same centre) to hold point ``kid``."""
    sx, sy, sz, s_ext, r2, reach = sphere
    dx = kpos[kid, 0] - sx
    dy = kpos[kid, 1] - sy
    dz = kpos[kid, 2] - sz
    d2 = dx * dx + dy * dy + dz * dz
    if d2 > r2:
        r2 = d2
        reach = np.sqrt(r2) * (1.0 + 1e-12) + s_ext
    return sx, sy, sz, s_ext, r2, reach


@nb.njit(cache=True)
def _sort_ascending(a: np.ndarray, n: int) -> None:
    """Insertion sort of ``a[:n]`` (a handful of entries)."""
    for i in range(1, n):
        x = a[i]
        j = i - 1
        while j >= 0 and a[j] > x:
            a[j + 1] = a[j]
            j -= 1
        a[j + 1] = x


@nb.njit(cache=True)
def _candidate_cells(
    tri: Tri,
    box: Box,
    labels: np.ndarray,
    p: np.ndarray,
    bins: Bins,
    cells: Cells,
    pn: np.ndarray,
    pd: np.ndarray,
    mark: np.ndarray,
    cand: np.ndarray,
) -> int:
    """The broken cells triangle ``tri`` may cross, into ``cand`` in ascending order (as a
    scan of all cells would meet them); their number. Those listed in the grid bins the
    triangle's ``box`` covers whose box meets it, but not those that, holding none of its
    vertices, have a face with all three outside (rejected before any clipping: no
    crossing keys made). ``mark[c] == t`` once cell ``c`` is looked at."""
    t, a, b, c = tri
    grid, gdim, bin_off, bin_cells = bins
    cfo, fnb, lo, hi = cells[0], cells[1], cells[2], cells[3]
    n = cfo.shape[0] - 1
    held = (labels[a], labels[b], labels[c])
    x0, y0, z0, x1, y1, z1 = _bin_range(box, grid, gdim)
    nc = 0
    for bx in range(x0, x1 + 1):
        for by in range(y0, y1 + 1):
            for bz in range(z0, z1 + 1):
                bb = (bx * gdim + by) * gdim + bz
                for j in range(bin_off[bb], bin_off[bb + 1]):
                    cell = bin_cells[j]
                    if mark[cell] == t:
                        continue
                    mark[cell] = t
                    if _disjoint(_cell_box(lo, hi, cell), box):
                        continue
                    if cell not in held and _outside(p, a, b, c, cell, n, cfo, fnb, pn, pd):
                        continue
                    cand[nc] = cell
                    nc += 1
    _sort_ascending(cand, nc)
    return nc


@nb.njit(cache=True)
def _start_polygon(tri: Tri, poly_k: np.ndarray, poly_s: np.ndarray) -> int:
    """The triangle as the polygon to clip (its edges supported by the mesh edges); its
    length."""
    poly_k[0] = tri[1]
    poly_k[1] = tri[2]
    poly_k[2] = tri[3]
    poly_s[0] = -1
    poly_s[1] = -2
    poly_s[2] = -3
    return 3


_KEEP = 0  # the face leaves the polygon as it is
_EMPTY = 1  # nothing of the polygon is on the cell's side of the face
_CUT = 2  # the face cuts the polygon


@nb.njit(cache=True)
def _sphere_verdict(sphere: Sphere, f: int, pn: np.ndarray, pd: np.ndarray, pnn: np.ndarray) -> int:
    """``_KEEP`` or ``_EMPTY`` if the sphere around the polygon's points is clear of face
    row ``f``'s plane (every point strictly inside, or strictly outside); else ``_CUT``
    (the points' side tests decide)."""
    sx, sy, sz, _, _, reach = sphere
    sc = pn[f, 0] * sx + pn[f, 1] * sy + pn[f, 2] * sz - pd[f]
    bound = pnn[f] * reach + 1e-12 * abs(pd[f])
    if sc + bound < 0.0:
        return _KEEP
    if sc - bound > 0.0:
        return _EMPTY
    return _CUT


@nb.njit(cache=True)
def _classify(
    m: int,
    cell: int,
    f: int,
    poly: Poly,
    kpos: np.ndarray,
    planes: Planes,
    cells: Cells,
) -> int:
    """The side and plane value of every point of the polygon ``poly_k[:m]`` against face
    row ``f`` of ``cell``, into ``poly_in`` and ``poly_v``: ``_KEEP`` if all are inside,
    ``_EMPTY`` if none is, else ``_CUT``."""
    poly_k, _, poly_in, poly_v, _, _ = poly
    pn, pd = planes[0], planes[1]
    cfo, fnb = cells[0], cells[1]
    g = _generator(fnb[f], cfo.shape[0] - 1)
    n_in = 0
    for i in range(m):
        k = poly_k[i]
        ins, val = _side(kpos[k, 0], kpos[k, 1], kpos[k, 2], f, cell, g, pn, pd)
        poly_in[i] = ins
        poly_v[i] = val
        if ins:
            n_in += 1
    if n_in == m:
        return _KEEP
    return _EMPTY if n_in == 0 else _CUT


@nb.njit(cache=True)
def _next(i: int, m: int) -> int:
    """The point after ``i`` around a polygon of ``m`` points."""
    return i + 1 if i + 1 < m else 0


@nb.njit(cache=True)
def _onward_support(inside: bool, g: int, sup: int) -> int:
    """The support of the clipped polygon's edge from the point where its edge supported
    by ``sup`` crosses the face towards ``g``: the face where the polygon leaves the cell
    (the edge started ``inside``), else the edge's own."""
    return g if inside else sup


@nb.njit(cache=True)
def _put_surface(surface: Surface, ns: int, lab: int, t: int, k0: int, k1: int, k2: int) -> None:
    """Row ``ns`` of the surface triangles: label, source triangle and key IDs."""
    s_lab, s_tri, s_key = surface
    s_lab[ns] = lab
    s_tri[ns] = t
    s_key[ns, 0] = k0
    s_key[ns, 1] = k1
    s_key[ns, 2] = k2


@nb.njit(cache=True)
def _emit_fan(t: int, cell: int, m: int, poly: Poly, surface: Surface, ns: int) -> int:
    """The convex piece ``poly_k[:m]`` of ``cell`` as a fan of surface triangles from row
    ``ns`` on: the new row count, -1 if the buffers are full."""
    poly_k = poly[0]
    s_lab, s_tri, s_key = surface
    for i in range(1, m - 1):
        if ns >= s_lab.shape[0]:
            return -1
        s_lab[ns] = cell
        s_tri[ns] = t
        s_key[ns, 0] = poly_k[0]
        s_key[ns, 1] = poly_k[i]
        s_key[ns, 2] = poly_k[i + 1]
        ns += 1
    return ns


@nb.njit(cache=True)
def _record_cap_edges(t: int, cell: int, m: int, poly: Poly, edges: Edges, ne: int) -> int:
    """The piece's edges on generator faces, reversed (the cap of ``cell`` towards the
    generator runs the other way), from row ``ne`` on: the new row count, -1 if the
    buffers are full."""
    poly_k, poly_s = poly[0], poly[1]
    e_tri, e_cell, e_gen, e_from, e_to = edges
    for i in range(m):
        if poly_s[i] >= 0:
            if ne >= e_tri.shape[0]:
                return -1
            e_tri[ne] = t
            e_cell[ne] = cell
            e_gen[ne] = poly_s[i]
            e_from[ne] = poly_k[_next(i, m)]
            e_to[ne] = poly_k[i]
            ne += 1
    return ne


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
    mesh: Mesh,
    planes: Planes,
    cells: Cells,
    bins: Bins,
    store: Store,
    scratch: Scratch,
    surface: Surface,
    edges: Edges,
    crossing: np.ndarray,
    cnt: np.ndarray,
) -> int:
    """The triangles from ``cnt[3]`` up to ``cnt[4]``, into the given buffers (counts
    ``cnt[0:3]``: keys, surface triangles, edges). Returns 0 when done; 1 on a polygon
    buffer overflow; 2, 3, 4, 5 when the key, key table, surface or edge buffers are full
    (``cnt`` then holds the counts before the triangle ``cnt[3]`` to redo; its new keys
    stay).

    A crossing triangle is clipped against each cell it may cross, face by face, keeping a
    sphere around its points (the triangle's, growing with every crossing point): a face
    plane the sphere is clear of leaves the polygon whole or empty. The loops stay in this
    one function and LLVM inlines the helpers (tuples of arrays keep them cheap to inline):
    a compiled call per cell or face would pay reference counting for every array it is
    handed, about doubling the time."""
    p, tris, labels = mesh
    pn, pd, pnn, crow, en, ed = planes
    cfo, fnb, broken, rlo, rhi = cells[0], cells[1], cells[4], cells[5], cells[6]
    table, keys, kpos = store
    poly_k, poly_s, poly_in, poly_v, new_k, new_s = scratch[0]
    loc_key, loc_id = scratch[1]
    mark, cand = scratch[2]
    region = (rlo[0], rlo[1], rlo[2], rhi[0], rhi[1], rhi[2])
    n = cfo.shape[0] - 1
    nk = cnt[0]
    ns = cnt[1]
    ne = cnt[2]
    cap_s = surface[0].shape[0]
    mark[:] = -1  # a redone triangle meets its cells again
    for t in range(cnt[3], cnt[4]):
        ns0 = ns
        ne0 = ne
        tri = (t, tris[t, 0], tris[t, 1], tris[t, 2])
        _, a, b, c = tri
        box = _triangle_box(p, a, b, c)
        whole = _whole_label(box, labels[a], labels[b], labels[c], region, broken)
        if whole == -2:
            any_piece = False
            sphere = _bounding_sphere(p, a, b, c)
            nloc = 0
            for ci in range(_candidate_cells(tri, box, labels, p, bins, cells, pn, pd, mark, cand)):
                cell = cand[ci]
                m = _start_polygon(tri, poly_k, poly_s)
                for f in range(cfo[cell], cfo[cell + 1]):
                    verdict = _sphere_verdict(sphere, f, pn, pd, pnn)
                    if verdict == _CUT:  # the sphere meets the plane: test the points
                        verdict = _classify(m, cell, f, scratch[0], kpos, planes, cells)
                    if verdict == _KEEP:
                        continue
                    if verdict == _EMPTY:
                        m = 0
                        break
                    # the face cuts the polygon: keep its inner part, with the crossings
                    g = _generator(fnb[f], n)
                    mm = 0
                    for i in range(m):
                        j = _next(i, m)
                        if poly_in[i]:
                            new_k[mm] = poly_k[i]
                            new_s[mm] = poly_s[i]
                            mm += 1
                        if poly_in[i] == poly_in[j]:
                            continue
                        key = _crossing_key(t, poly_s[i], cell, g, f, n, tris, crow)
                        kid = _local_id(key, loc_key, loc_id, nloc)
                        slot = np.int64(-1)  # known to the triangle: not looked up
                        if kid < 0:
                            slot = _slot(table, keys, key)
                            kid = table[slot]
                        if kid < 0:
                            code = _add_key(key, nk, p.shape[0], slot, table, keys)
                            if code != 0:
                                return _pause(cnt, code, t, nk, ns0, ne0)
                            kid = nk
                            nk += 1
                            if key[0] == 1:
                                x0, x1, x2 = _edge_point(key, pd.shape[0], p, en, ed)
                            else:
                                edge = (poly_k[i], poly_v[i], poly_k[j], poly_v[j])
                                x0, x1, x2 = _triple_point(
                                    key, f, tri, edge, p, kpos, pn, pd, cfo, fnb
                                )
                            kpos[kid, 0] = x0
                            kpos[kid, 1] = x1
                            kpos[kid, 2] = x2
                        nloc = _remember(key, kid, slot, loc_key, loc_id, nloc)
                        if mm >= MAXP - 1:
                            return _pause(cnt, 1, t, nk, ns0, ne0)
                        new_k[mm] = kid
                        new_s[mm] = _onward_support(poly_in[i], g, poly_s[i])
                        mm += 1
                        sphere = _widened(sphere, kpos, kid)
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
                ns = _emit_fan(t, cell, m, scratch[0], surface, ns)
                if ns < 0:
                    return _pause(cnt, 4, t, nk, ns0, ne0)
                ne = _record_cap_edges(t, cell, m, scratch[0], edges, ne)
                if ne < 0:
                    return _pause(cnt, 5, t, nk, ns0, ne0)
            crossing[t] = any_piece
            if any_piece:
                continue
            whole = -1
        if ns >= cap_s:
            return _pause(cnt, 4, t, nk, ns0, ne0)
        _put_surface(surface, ns, whole, t, a, b, c)
        ns += 1
    return _pause(cnt, 0, cnt[4], nk, ns, ne)


@nb.njit(cache=True)
def _mesh_keys(p: np.ndarray) -> Store:
    """The key store: the table of new points (types 1 and 2; empty), and the key rows
    and positions, mesh vertex ``v`` as key ID ``v``."""
    table = np.full(4096, -1, dtype=np.int64)  # open addressing: slot -> key ID
    keys = np.empty((max(16, 2 * p.shape[0]), 5), dtype=np.int64)
    kpos = np.empty((max(16, 2 * p.shape[0]), 3))
    for v in range(p.shape[0]):
        keys[v, 0] = 0
        keys[v, 1] = v
        keys[v, 2] = 0
        keys[v, 3] = 0
        keys[v, 4] = 0
        kpos[v, 0] = p[v, 0]
        kpos[v, 1] = p[v, 1]
        kpos[v, 2] = p[v, 2]
    return table, keys, kpos


@nb.njit(cache=True)
def _scratch(n_cells: int) -> Scratch:
    """The polygon buffers, the triangle's point cache and the candidate cell buffers."""
    poly = (
        np.empty(MAXP, dtype=np.int64),
        np.empty(MAXP, dtype=np.int64),
        np.empty(MAXP, dtype=np.bool_),
        np.empty(MAXP),
        np.empty(MAXP, dtype=np.int64),
        np.empty(MAXP, dtype=np.int64),
    )
    local = (np.empty((64, 5), dtype=np.int64), np.empty(64, dtype=np.int64))
    candidates = (np.empty(n_cells, dtype=np.int64), np.empty(n_cells, dtype=np.int64))
    return poly, local, candidates


@nb.njit(cache=True)
def _grown(
    code: int, store: Store, surface: Surface, edges: Edges, nk: int, first: int
) -> tuple[Store, Surface, Edges]:
    """The buffers with the full one (pause ``code`` of :func:`_cut_range`) doubled, or
    the key table rehashed (``first..nk-1`` its keys)."""
    table, keys, kpos = store
    if code == 2:
        store = (table, grow(keys, nk + 1), grow(kpos, nk + 1))
    elif code == 3:
        store = (_rehash(table, keys, first, nk), keys, kpos)
    elif code == 4:
        s_lab, s_tri, s_key = surface
        need = s_lab.shape[0] + 1
        surface = (grow(s_lab, need), grow(s_tri, need), grow(s_key, need))
    else:
        e_tri, e_cell, e_gen, e_from, e_to = edges
        need = e_tri.shape[0] + 1
        edges = (
            grow(e_tri, need),
            grow(e_cell, need),
            grow(e_gen, need),
            grow(e_from, need),
            grow(e_to, need),
        )
    return store, surface, edges


@nb.njit(cache=True)
def _normal_lengths(pn: np.ndarray) -> np.ndarray:
    """The length of every face row's plane normal (for the bounding-sphere tests)."""
    pnn = np.empty(pn.shape[0])
    for f in range(pn.shape[0]):
        pnn[f] = np.sqrt(pn[f, 0] * pn[f, 0] + pn[f, 1] * pn[f, 1] + pn[f, 2] * pn[f, 2])
    return pnn


@nb.njit(cache=True)
def cut_frame(
    p: np.ndarray,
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
) -> tuple[Planes, Cells, Bins]:
    """What every triangle's cut reads: the planes, the cells and their grid."""
    planes = (pn, pd, _normal_lengths(pn), crow, np.concatenate((pn, rn)), np.concatenate((pd, rd)))
    cells = (cell_face_off, face_nb, lo, hi, broken, rlo, rhi)
    return planes, cells, _cell_grid(p, lo, hi, broken)


@nb.njit(cache=True)
def _cut_span(
    mesh: Mesh,
    frame: tuple[Planes, Cells, Bins],
    t0: int,
    t1: int,
    crossing: np.ndarray,
) -> tuple[Store, Surface, Edges, np.ndarray, int]:
    """The triangles ``t0..t1-1`` cut into fresh buffers (grown and the triangle redone
    whenever one is full; key IDs from ``len(p)`` on in order of first appearance):
    ``(store, surface, edges, cnt, code)``, ``cnt`` as :func:`_cut_range` leaves it
    (counts, the triangle it stopped at), ``code`` 0 or 1 (polygon buffer overflow)."""
    p = mesh[0]
    planes, cells, bins = frame
    scratch = _scratch(cells[4].shape[0])
    store = _mesh_keys(p)
    cap_s = t1 - t0 + 1024
    surface = (
        np.empty(cap_s, dtype=np.int64),
        np.empty(cap_s, dtype=np.int64),
        np.empty((cap_s, 3), dtype=np.int64),
    )
    cap_e = 4096
    edges = (
        np.empty(cap_e, dtype=np.int64),
        np.empty(cap_e, dtype=np.int64),
        np.empty(cap_e, dtype=np.int64),
        np.empty(cap_e, dtype=np.int64),
        np.empty(cap_e, dtype=np.int64),
    )
    cnt = np.zeros(5, dtype=np.int64)
    cnt[0] = p.shape[0]
    cnt[3] = t0
    cnt[4] = t1
    while True:
        code = _cut_range(mesh, planes, cells, bins, store, scratch, surface, edges, crossing, cnt)
        if code <= 1:
            break
        # a buffer was full: grow it and redo the triangle (its keys are found again)
        store, surface, edges = _grown(code, store, surface, edges, cnt[0], p.shape[0])
    return store, surface, edges, cnt, code


@nb.njit(cache=True, nogil=True)
def cut_part(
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
    t0: int,
    t1: int,
    crossing: np.ndarray,
) -> tuple[Store, Surface, Edges, int, int, int]:
    """The triangles ``t0..t1-1`` cut on their own (GIL free), their ``crossing`` flags
    written: the key store (``nk`` keys), surface triangles and edges (trimmed), ``(store,
    surface, edges, nk, code, stop)``: ``code`` 1 when the polygon buffer overflowed at
    triangle ``stop`` (its surface rows dropped, its new keys kept), else 0. Each part
    makes its own :func:`cut_frame` (arrays made by one compiled call and handed to
    several threads would have their reference counts contended: ~6% slower)."""
    frame = cut_frame(p, pn, pd, crow, rn, rd, cell_face_off, face_nb, lo, hi, broken, rlo, rhi)
    mesh = (p, tris, labels)
    store, surface, edges, cnt, code = _cut_span(mesh, frame, t0, t1, crossing)
    ns, ne = cnt[1], cnt[2]
    s_lab, s_tri, s_key = surface
    e_tri, e_cell, e_gen, e_from, e_to = edges
    kept = (s_lab[:ns], s_tri[:ns], s_key[:ns])
    cap = (e_tri[:ne], e_cell[:ne], e_gen[:ne], e_from[:ne], e_to[:ne])
    return store, kept, cap, cnt[0], code, cnt[3]


@nb.njit(cache=True)
def mark_edge_ends(keys: np.ndarray, first: int, nk: int, met: np.ndarray) -> None:
    """``met[v] = True`` for both ends ``v`` of the mesh edge of every mesh-edge key among
    the key rows ``first..nk-1``."""
    for kid in range(first, nk):
        if keys[kid, 0] == 1:
            met[keys[kid, 1]] = True
            met[keys[kid, 2]] = True


@nb.njit(cache=True)
def join_keys(
    store: Store,
    nk: int,
    met: np.ndarray,
    part_keys: np.ndarray,
    part_kpos: np.ndarray,
    nv: int,
    share: bool,
) -> tuple[Store, int, np.ndarray]:
    """A later part's new keys (its rows ``nv..``) appended to the joined ``store`` of
    ``nk`` keys, but those it already has: only mesh-edge keys can be met by two parts (a
    Voronoi-edge key names its triangle), and only those whose edge ends are both ``met``
    (:func:`mark_edge_ends` of the joined keys) are looked up. With ``share``, those
    appended are entered in the table and ``met`` for the parts after. ``(store, nk,
    kmap)``: ``kmap[i]`` is the joined ID of the part's key ``nv + i``. A key's position
    depends on the key alone, so the joined positions are those the sequential cut
    computes."""
    table, keys, kpos = store
    m = part_keys.shape[0] - nv
    keys = grow(keys, nk + m)
    kpos = grow(kpos, nk + m)
    kmap = np.empty(m, dtype=np.int64)
    for i in range(m):
        r = nv + i
        kid = -1
        slot = np.int64(-1)
        u, w = part_keys[r, 1], part_keys[r, 2]
        edge_key = part_keys[r, 0] == 1
        if edge_key and (share or (met[u] and met[w])):
            if share and 2 * (nk - nv + 1) > table.shape[0]:
                table = _rehash(table, keys, nv, nk)
            key = (1, u, w, part_keys[r, 3], part_keys[r, 4])
            slot = _slot(table, keys, key)
            kid = table[slot]
        if kid < 0:
            kid = nk
            for q in range(5):
                keys[nk, q] = part_keys[r, q]
            for q in range(3):
                kpos[nk, q] = part_kpos[r, q]
            if share and slot >= 0:
                table[slot] = nk
                met[u] = True
                met[w] = True
            nk += 1
        kmap[i] = kid
    return (table, keys, kpos), nk, kmap


@nb.njit(cache=True, nogil=True)
def renumber(ids: np.ndarray, kmap: np.ndarray, nv: int) -> None:
    """Key IDs ``ids`` (any shape, C order) of a part renumbered in place: ``k >= nv``
    becomes ``kmap[k - nv]``."""
    flat = ids.reshape(-1)
    for i in range(flat.shape[0]):
        k = flat[i]
        if k >= nv:
            flat[i] = kmap[k - nv]


#: The fewest triangles worth a part of their own (smaller meshes are cut in one go).
MIN_PART_TRIANGLES = 4096
#: A clipped triangle's cost in whole triangles' (measured on the bunny: ~0.8 us, ~16 ns).
CLIP_COST = 50
#: The least work, in whole triangles' cost, worth splitting (~3 ms): below it the parts'
#: overhead and the threads' contention for memory take back what the second core gains.
MIN_SPLIT_WORK = 200_000
#: One triangle in this many is looked at to estimate how many are clipped.
SAMPLE_STEP = 16


@nb.njit(cache=True)
def sampled_work(
    tris: np.ndarray, labels: np.ndarray, broken: np.ndarray, step: int, clip_cost: int
) -> int:
    """The cut's work in whole triangles' cost, estimated from every ``step``-th triangle:
    those whose vertices lie in different cells, one of them broken, are clipped."""
    clipped = 0
    for t in range(0, tris.shape[0], step):
        la, lb, lc = labels[tris[t, 0]], labels[tris[t, 1]], labels[tris[t, 2]]
        if la == lb and lb == lc:
            continue
        if (la >= 0 and broken[la]) or (lb >= 0 and broken[lb]) or (lc >= 0 and broken[lc]):
            clipped += 1
    return int(tris.shape[0] + clip_cost * step * clipped)


def part_ranges(tris: np.ndarray, labels: np.ndarray, broken: np.ndarray) -> list[tuple[int, int]]:
    """Even triangle ranges, one per engine thread; one range for fewer than ``2 *
    MIN_PART_TRIANGLES`` triangles or an estimated work under ``MIN_SPLIT_WORK``."""
    n = len(tris)
    if n < 2 * MIN_PART_TRIANGLES or engine_threads() <= 1:
        return [(0, n)]
    if sampled_work(tris, labels, broken, SAMPLE_STEP, CLIP_COST) < MIN_SPLIT_WORK:
        return [(0, n)]
    return split_even(n, min_size=MIN_PART_TRIANGLES)


def cut_in_parts(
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
    ranges: Sequence[tuple[int, int]] | None = None,
) -> tuple[Any, ...]:
    """Split every triangle among the broken cells: :func:`cut_part` over consecutive
    triangle ``ranges`` covering the mesh (default: :func:`part_ranges`) on the engine's
    threads, joined into exactly what one part over all of them gives.

    Returns ``(keys, kpos, s_lab, s_tri, s_key, e_tri, e_cell, e_gen, e_from, e_to,
    crossing, status)``: the key table and positions; surface triangles (label: cell or
    -1 = remainder; source triangle; three key IDs), as lists of the parts' rows in
    order (the caller concatenates them); directed cap-boundary edges (already reversed:
    the cap of cell ``e_cell`` towards generator ``e_gen``) with their source triangle;
    per triangle whether it was split; status 0, or 1 on a buffer overflow."""
    if ranges is None:
        ranges = part_ranges(tris, labels, broken)
    args = (p, tris, labels, pn, pd, crow, rn, rd, cell_face_off, face_nb, lo, hi, broken)
    crossing = np.zeros(len(tris), dtype=np.bool_)
    parts = run_parts(cut_part, [(*args, rlo, rhi, t0, t1, crossing) for t0, t1 in ranges])
    return _joined(parts, crossing, len(p))


def _joined(parts: list[tuple[Any, ...]], crossing: np.ndarray, nv: int) -> tuple[Any, ...]:
    """The parts' results (of :func:`cut_part`, in triangle order) as the sequential cut
    gives them: later parts' new keys renumbered in order of first appearance after the
    earlier parts' keys (shared mesh-edge keys take the earlier IDs), their key IDs
    renumbered (in place); after a polygon-buffer overflow, what the sequential cut had
    when it stopped there."""
    store, surface, edges, nk, code, stop = parts[0]
    surfaces, cap_edges = [surface], [edges]
    met = np.zeros(nv, dtype=np.bool_)
    if len(parts) > 1:
        mark_edge_ends(store[1], nv, nk, met)
    for i in range(1, len(parts)):
        if code != 0:
            break
        part_store, surface, edges, part_nk, code, stop = parts[i]
        part_keys, part_kpos = part_store[1][:part_nk], part_store[2][:part_nk]
        share = i + 1 < len(parts)
        store, nk, kmap = join_keys(store, nk, met, part_keys, part_kpos, nv, share)
        for ids in (surface[2], edges[3], edges[4]):
            renumber(ids, kmap, nv)
        surfaces.append(surface)
        cap_edges.append(edges)
    if code != 0:
        crossing[stop:] = False  # the sequential cut did not get there
    joined_edges = [np.concatenate(column) for column in zip(*cap_edges, strict=True)]
    return (
        store[1][:nk],
        store[2][:nk],
        [s[0] for s in surfaces],
        [s[1] for s in surfaces],
        [s[2] for s in surfaces],
        *joined_edges,
        crossing,
        code,
    )
