"""Compound collision shapes: the prepared convex decomposition ∩ each fragment's cell
(Müller, Chentanez & Kim 2013, volumetric approximate convex decompositions).

A fragment within one cell whose convex hull exceeds it by at most
``SINGLE_SHAPE_EXCESS`` keeps that one shape. Otherwise, for every hull ``H`` of the
source's decomposition it reaches, its shape is the exact convex hull of its part inside
``K = H ∩ region`` (the fragment's triangles clipped to ``K`` and the corners of ``K``
inside the fragment), bounded by ``K``'s planes:

* the *region* of a broken cell's fragment is its cell, so fragments of different cells
  never interpenetrate (neighbours share the cell's face plane exactly);
* a remainder fragment's regions are the unbroken cells and the pieces of the outside of
  the aligned pattern region (each convex) for the hulls a broken cell may touch; a hull
  no broken cell touches stays whole;
* the hull trims ``K`` to what the fragment reaches; islands of one cell whose shapes
  would overlap are parted by a plane; every shape covers its part of the fragment, so
  the shapes together cover it.

A shape over the vertex budget becomes the intersection of its largest faces' planes
(a superset: still covering). A fragment with more than ``max_hulls`` shapes has its
neighbouring shapes merged, cheapest first (the merged hull adds the least volume).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cleave.engine._parallel import engine_threads, run_parts, run_pulled, split_weighted
from cleave.engine.collision import _collision_kernel as kern
from cleave.engine.collision.merge import merge_shapes
from cleave.engine.collision.pieces import Piece, piece_planes, piece_volume
from cleave.engine.cut.fast import canonical_planes
from cleave.engine.placement.cells import AlignedCells
from cleave.engine.source.inside import inside_mesh, inside_surface
from cleave.engine.source.surface import Source
from cleave.prep.model import ConvexPiece, SurfaceMesh
from cleave_geometry import _clip_kernel as clipk
from cleave_geometry.clip import clip_box, clip_buffers
from cleave_geometry.triangles import cross

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Shapes below this fraction of their fragment's volume are dropped (slivers).
MIN_SHAPE_FRACTION = 1e-7
#: A fragment within one cell keeps a single shape when that shape exceeds it by at
#: most this fraction of its volume; a more concave one is split by the hulls. 0.2 (was
#: 0.1 before engine version 7): on the bunny's 200 cells, over five impacts, 116
#: fragments instead of 197 take the per-hull path (a fifth less CPU in the shapes), the
#: median excess goes from ~7 % to ~9 % and the p90 (the split fragments') stays ~22 %.
SINGLE_SHAPE_EXCESS = 0.2


def _fibonacci(count: int) -> FloatArray:
    i = np.arange(count) + 0.5
    phi = np.arccos(1.0 - 2.0 * i / count)
    theta = np.pi * (1.0 + 5.0**0.5) * i
    return np.column_stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)])


#: The directions whose farthest points approximate a shape's hull (which of its faces
#: bound the shape): near-uniform on the sphere.
GUIDE_DIRECTIONS = np.ascontiguousarray(_fibonacci(96))
_HUGE = 1e300


@dataclass(frozen=True, eq=False)
class HullSet:
    """A source's convex decomposition as polytopes (face lists with exact planes),
    relative to ``ref``, with per-source-triangle candidate hulls."""

    ref: FloatArray
    lo: FloatArray
    hi: FloatArray
    poly: tuple[
        Any, ...
    ]  # vertices, vertex offsets, face starts, face vertices, planes, face offsets
    tri_off: IntArray
    tri_hulls: IntArray
    tri_inside: NDArray[np.bool_]
    #: The hulls' vertices inside the source: ``(hull, point)`` rows (they can be corners
    #: of a shape that no triangle reaches).
    inner_hull: IntArray
    inner_points: FloatArray
    eps: float

    @property
    def count(self) -> int:
        """Number of hulls."""
        return len(self.lo)

    def kernel_args(self) -> tuple[Any, ...]:
        """What the kernels read: ``(tri_off, tri_hulls, tri_inside, lo, hi,
        plane_offsets, planes)``."""
        return (
            self.tri_off,
            self.tri_hulls,
            self.tri_inside,
            self.lo,
            self.hi,
            self.poly[5],
            self.poly[4],
        )


@dataclass(frozen=True, eq=False)
class FragmentPart:
    """What the shapes need of one fragment: its cell (-1: remainder), the cells whose
    tiny islands it absorbed, its closed mesh, each triangle's source triangle (-1 for
    cut faces) and the cell of the island each triangle came from (-1: remainder)."""

    cell: int
    merged: tuple[int, ...]
    mesh: SurfaceMesh
    source_triangles: IntArray
    volume: float
    triangle_cells: IntArray


def hull_set(source: Source) -> HullSet:
    """The source's hulls as polytopes (computed once per source). A source without a
    decomposition gets one hull: its bounding box."""
    cached: HullSet | None = source._cache.get("hull_set")
    if cached is not None:
        return cached
    ref = np.asarray(source.centre, dtype=np.float64)
    eps = 1e-10 * max(source.size, 1e-300)
    pieces = list(source.hulls)
    if not pieces:
        lo, hi = source.bounds[0] - ref, source.bounds[1] - ref
        pad = 1e-6 * max(source.size, 1e-300)
        pieces = [_box_piece(lo - pad + ref, hi + pad + ref)]
    polys = [_hull_polytope(h.vertices - ref, h.triangles, eps) for h in pieces]
    polys = [p for p in polys if p is not None]
    if not polys:
        lo, hi = source.bounds[0] - ref, source.bounds[1] - ref
        polys = [_hull_polytope(*_box_arrays(lo, hi), eps)]
    poly = _concat_polytopes([p for p in polys if p is not None])
    lo = np.array([p[0].min(axis=0) for p in polys if p is not None])
    hi = np.array([p[0].max(axis=0) for p in polys if p is not None])
    pos = source.centred_positions()
    tris = np.ascontiguousarray(source.surface.triangles, dtype=np.int64)
    tri_off, tri_hulls, tri_in = kern.triangle_hulls(pos, tris, lo, hi, poly[5], poly[4], eps)
    owner = np.repeat(np.arange(len(polys)), np.diff(poly[1]))
    inner = inside_mesh(source, poly[0] + ref)
    out = HullSet(ref, lo, hi, poly, tri_off, tri_hulls, tri_in, owner[inner], poly[0][inner], eps)
    source._cache["hull_set"] = out
    return out


def _box_arrays(lo: FloatArray, hi: FloatArray) -> tuple[FloatArray, NDArray[np.int32]]:
    piece = _box_piece(lo, hi)
    return piece.vertices, piece.triangles


def _box_piece(lo: FloatArray, hi: FloatArray) -> ConvexPiece:
    """The box ``[lo, hi]`` as a convex piece (outward triangles)."""
    P = clipk.poly_buffers(16, 16)
    nv, nf = clipk.box_into(P, np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64))
    verts, tris = clipk.triangulate(P, nv, nf)
    return ConvexPiece(vertices=verts, triangles=tris)


def _hull_polytope(
    verts: FloatArray, tris: NDArray[np.integer], eps: float
) -> tuple[FloatArray, IntArray, IntArray, FloatArray] | None:
    """The polytope bounded by a hull's triangle planes (its box clipped by them)."""
    verts = np.ascontiguousarray(verts, dtype=np.float64)
    if len(verts) < 4 or len(tris) < 4:
        return None
    c = verts[np.asarray(tris, dtype=np.int64)]
    n = cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
    length = np.linalg.norm(n, axis=1)
    ok = length > 1e-12 * max(float(np.max(length)), 1e-300)
    n = n[ok] / length[ok, None]
    d = np.einsum("ij,ij->i", n, c[ok, 0])
    # the support of the hull's own vertices along each normal (covers them exactly)
    d = np.maximum(d, (verts @ n.T).max(axis=0))
    planes = np.ascontiguousarray(np.column_stack([n, d]))
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    pad = 1e-9 * max(float(np.max(hi - lo)), 1e-300)
    P, Q, W = clip_buffers()
    nv, nf = clipk.box_into(P, lo - pad, hi + pad)
    status, nv, nf = clipk.clip_all(P, nv, nf, Q, W, planes, eps)
    if status == clipk.EMPTY or nv < 4:
        return None
    out: tuple[FloatArray, IntArray, IntArray, FloatArray] = clipk.compact(P, nv, nf)
    return out


def _concat_polytopes(
    polys: list[tuple[FloatArray, IntArray, IntArray, FloatArray]],
) -> tuple[Any, ...]:
    """Stored polytopes as one CSR: ``(vertices, vertex_offsets, face_starts,
    face_vertices, planes, face_offsets)`` (face vertices relative to their polytope)."""
    vo = np.zeros(len(polys) + 1, dtype=np.int64)
    fo = np.zeros(len(polys) + 1, dtype=np.int64)
    np.cumsum([len(p[0]) for p in polys], out=vo[1:])
    np.cumsum([len(p[3]) for p in polys], out=fo[1:])
    starts = [np.zeros(1, dtype=np.int64)]
    total = 0
    for p in polys:
        starts.append(p[1][1:] + total)
        total += int(p[1][-1])
    return (
        np.ascontiguousarray(np.concatenate([p[0] for p in polys])),
        vo,
        np.concatenate(starts),
        np.concatenate([p[2] for p in polys]).astype(np.int64),
        np.ascontiguousarray(np.concatenate([p[3] for p in polys])),
        fo,
    )


@dataclass(frozen=True, eq=False)
class Regions:
    """The convex regions shapes are cut to, relative to the hull set's ``ref``: the
    cells (``0..n-1``), the outside pieces, then the whole space (last). Per region: its
    kind (:data:`kern.OWN` for broken cells, :data:`kern.SPLIT` for unbroken cells and
    outside pieces, :data:`kern.WHOLE`), box, planes (CSR) and cell (-1: none)."""

    kind: IntArray
    lo: FloatArray
    hi: FloatArray
    plane_off: IntArray
    planes: FloatArray
    cell: IntArray
    cell_poly: tuple[Any, ...]
    outside: IntArray  # the outside pieces' region ids

    @property
    def whole(self) -> int:
        """The id of the whole-space region."""
        return len(self.kind) - 1


def regions(
    cells: AlignedCells, broken: NDArray[np.bool_], hs: HullSet, box: FloatArray
) -> Regions:
    """The regions of one request (``box``: the source's bounds, relative to ``ref``)."""
    ref = hs.ref
    n = cells.count
    rn = np.ascontiguousarray(cells.region_normals)
    rd = np.ascontiguousarray(cells.region_offsets - rn @ ref)
    pn, pd, _ = canonical_planes(cells, rn, rd, ref)
    cell_planes = np.ascontiguousarray(np.column_stack([pn, pd]))
    cfo = np.ascontiguousarray(cells.cell_face_offsets, dtype=np.int64)
    cell_poly = (
        np.ascontiguousarray(cells.vertices - ref),
        np.ascontiguousarray(cells.cell_vertex_offsets, dtype=np.int64),
        np.ascontiguousarray(cells.face_vertex_offsets, dtype=np.int64),
        np.ascontiguousarray(cells.face_vertices, dtype=np.int64),
        cell_planes,
        cfo,
    )
    pieces = _outside_pieces(rn, rd, box)
    kinds = np.concatenate(
        [np.where(broken, kern.OWN, kern.SPLIT), np.full(len(pieces), kern.SPLIT), [kern.WHOLE]]
    ).astype(np.int64)
    lo = np.vstack([cells.lo - ref, np.full((len(pieces) + 1, 3), -_HUGE)])
    hi = np.vstack([cells.hi - ref, np.full((len(pieces) + 1, 3), _HUGE)])
    counts = [len(p) for p in pieces]
    # region r's planes are rows plane_off[r]..plane_off[r + 1]: the cells', the outside
    # pieces' after them, none for the whole space
    ends = cfo[-1] + np.cumsum(np.asarray(counts, dtype=np.int64))
    plane_off = np.concatenate([cfo, ends, ends[-1:] if len(ends) else cfo[-1:]])
    plane_off = plane_off.astype(np.int64)
    planes = np.vstack([cell_planes, *pieces]) if pieces else cell_planes
    cell = np.concatenate([np.arange(n), np.full(len(pieces) + 1, -1)]).astype(np.int64)
    outside = np.arange(n, n + len(pieces), dtype=np.int64)
    return Regions(kinds, lo, hi, plane_off, np.ascontiguousarray(planes), cell, cell_poly, outside)


def _outside_pieces(rn: FloatArray, rd: FloatArray, box: FloatArray) -> list[FloatArray]:
    """The outside of the region ``{x : rn · x <= rd}`` as convex pieces (piece ``k``:
    beyond plane ``k``, inside the planes before it), those the box reaches."""
    corners = np.array(
        [[box[i & 1, 0], box[(i >> 1) & 1, 1], box[(i >> 2) & 1, 2]] for i in range(8)]
    )
    beyond = (corners @ rn.T - rd).max(axis=0) > 0
    out = []
    for k in np.flatnonzero(beyond).tolist():
        # only the earlier planes the box reaches: the others hold wherever the mesh is
        rows = [np.append(-rn[k], -rd[k])]
        rows += [np.append(rn[i], rd[i]) for i in range(k) if beyond[i]]
        out.append(np.asarray(rows, dtype=np.float64))
    return out


def _fragment_regions(part: FragmentPart, reg: Regions, remainder_cells: IntArray) -> IntArray:
    """The regions a fragment's shapes are cut to: its cell and the cells it absorbed
    islands of; for remainder parts the whole space, the unbroken cells and the outside
    pieces."""
    own = [c for c in (part.cell, *part.merged) if c >= 0]
    ids = list(dict.fromkeys(own))
    if part.cell < 0 or -1 in part.merged:
        ids = [*ids, reg.whole, *remainder_cells.tolist(), *reg.outside.tolist()]
    return np.asarray(ids, dtype=np.int64)


def compound_shapes(
    source: Source,
    cells: AlignedCells,
    broken: NDArray[np.bool_],
    parts: list[FragmentPart],
    budget: int,
    max_hulls: int,
    skin: float = 1e-4,
) -> list[tuple[ConvexPiece, ...]]:
    """The collision shapes of every fragment (mesh coordinates), at most ``max_hulls``
    each, each with at most ``budget`` vertices. Shapes of fragments that share a cell
    (its islands) are kept apart by a plane where their hulls would overlap; every shape
    is then scaled by ``1 - skin`` about its centroid, so that no two fragments' shapes
    touch exactly (physics engines make bogus deep contacts between convex shapes that
    touch face on face)."""
    if not parts:
        return []
    hs = hull_set(source)
    box = np.asarray(source.bounds - hs.ref)
    reg = regions(cells, broken, hs, box)
    touched = _touched(hs, reg, broken)
    n = cells.count
    unbroken = np.flatnonzero(~broken & _boxes_overlap(reg.lo[:n], reg.hi[:n], box))
    fregs = [_fragment_regions(p, reg, unbroken) for p in parts]
    # with one remainder island, a hull no broken cell touches holds nothing else: the
    # prepared hull itself is its shape
    rest = [f for f, ids in enumerate(fregs) if reg.whole in ids.tolist()]
    direct = len(rest) == 1
    raw = _shapes(source, hs, reg, touched, parts, fregs, budget, direct)
    if direct:
        raw[rest[0]] += _untouched_hulls(source, hs, touched, budget)
    kept = [
        [(v, t) for v, t, vol in shapes if vol > MIN_SHAPE_FRACTION * part.volume]
        for part, shapes in zip(parts, raw, strict=True)
    ]
    separate_neighbours(kept, _sharing(parts, fregs, reg), budget, hs.eps)
    for f, shapes in enumerate(kept):
        if len(shapes) > max_hulls:
            others = [p for g, other in enumerate(kept) if g != f for p in other]
            kept[f] = merge_shapes(shapes, max_hulls, budget, hs.eps, others)
    return _skinned(kept, skin, hs.ref)


def _skinned(
    kept: list[list[Piece]], skin: float, ref: FloatArray
) -> list[tuple[ConvexPiece, ...]]:
    """Every shape's vertices scaled by ``1 - skin`` about their centroid, moved by
    ``ref`` (all shapes at once: the sums run row by row, as ``mean(axis=0)`` does)."""
    flat = [v for shapes in kept for v, _ in shapes]
    if not flat:
        return [() for _ in kept]
    counts = np.array([len(v) for v in flat], dtype=np.int64)
    starts = _offsets(counts)[:-1]
    verts = np.concatenate(flat)
    mid = np.add.reduceat(verts, starts, axis=0) / counts[:, None]
    mid_rows = np.repeat(mid, counts, axis=0)
    moved = mid_rows + (verts - mid_rows) * (1.0 - skin) + ref
    out: list[tuple[ConvexPiece, ...]] = []
    i = 0
    for shapes in kept:
        row = []
        for _, t in shapes:
            row.append(ConvexPiece(vertices=moved[starts[i] : starts[i] + counts[i]], triangles=t))
            i += 1
        out.append(tuple(row))
    return out


def _sharing(
    parts: list[FragmentPart], fregs: list[IntArray], reg: Regions
) -> list[tuple[int, int]]:
    """The pairs of fragments whose shapes may overlap: those sharing a region (the
    islands of one cell, an absorbed island's cell, the remainder's regions)."""
    owners: dict[int, list[int]] = {}
    for f, ids in enumerate(fregs):
        for r in ids.tolist():
            owners.setdefault(r, []).append(f)
    pairs = {(a, b) for fs in owners.values() for i, a in enumerate(fs) for b in fs[i + 1 :]}
    return sorted(pairs)


def separate_neighbours(
    shapes: list[list[Piece]], pairs: list[tuple[int, int]], budget: int, eps: float
) -> None:
    """Where a shape of fragment ``a`` overlaps one of fragment ``b`` (``pairs``), clip
    both by the plane through their overlap's centre, normal to the line between their
    centres (in place). The overlap holds no more than a sliver of either fragment."""
    for a, b in pairs:
        for i in range(len(shapes[a])):
            for k in range(len(shapes[b])):
                split = _split_plane(shapes[a][i], shapes[b][k], eps)
                if split is None:
                    continue
                shapes[a][i] = _cut_piece(shapes[a][i], split, budget, eps)
                shapes[b][k] = _cut_piece(shapes[b][k], -split, budget, eps)
    for f in range(len(shapes)):
        shapes[f] = [p for p in shapes[f] if len(p[1]) >= 4]


def _split_plane(s: Piece, t: Piece, eps: float) -> FloatArray | None:
    """The plane ``(n, d)`` (``s`` on its inner side) that parts two overlapping convex
    pieces, or ``None`` when they do not overlap."""
    lo = np.maximum(s[0].min(axis=0), t[0].min(axis=0))
    hi = np.minimum(s[0].max(axis=0), t[0].max(axis=0))
    if not np.all(hi > lo + eps):
        return None
    verts, _, vol = clip_box(lo, hi, np.vstack([piece_planes(s), piece_planes(t)]), eps)
    if not vol > 0:
        return None
    n = t[0].mean(axis=0) - s[0].mean(axis=0)
    length = float(np.linalg.norm(n))
    if length == 0.0:
        return None
    n /= length
    return np.append(n, float(verts.mean(axis=0) @ n))


def _cut_piece(piece: Piece, plane: FloatArray, budget: int, eps: float) -> Piece:
    """The convex piece on the inner side of ``plane`` (within the vertex budget)."""
    verts = piece[0]
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    v, t, _ = clip_box(lo, hi, np.vstack([piece_planes(piece), plane[None]]), eps)
    if len(v) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int32)
    buffers = clip_buffers()
    rv, rt = kern.reduce_to_budget(v, t.astype(np.int64), budget, eps, buffers)
    return rv, rt.astype(np.int32)


def _boxes_overlap(lo: FloatArray, hi: FloatArray, box: FloatArray) -> NDArray[np.bool_]:
    """Whether each box of ``lo, hi`` meets ``box`` (``(2, 3)``; boundaries included)."""
    return _box_pairs(lo, hi, box[None, 0], box[None, 1])[:, 0]


def _touched(hs: HullSet, reg: Regions, broken: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Per hull, whether a broken cell's box overlaps its box (then its remainder part
    is split by the unbroken cells)."""
    b = np.flatnonzero(broken)
    if len(b) == 0:
        return np.zeros(hs.count, dtype=bool)
    hit = _box_pairs(hs.lo, hs.hi, reg.lo[b], reg.hi[b])
    return np.asarray(hit.any(axis=1))


def _box_pairs(
    lo: FloatArray, hi: FloatArray, other_lo: FloatArray, other_hi: FloatArray
) -> NDArray[np.bool_]:
    """Whether box ``i`` of ``lo, hi`` meets box ``j`` of the others (boundaries
    included), ``[i, j]``: one axis at a time (faster than ``np.all`` over the last)."""
    out = np.ones((len(lo), len(other_lo)), dtype=np.bool_)
    for k in range(3):
        out &= hi[:, None, k] >= other_lo[None, :, k]
        out &= lo[:, None, k] <= other_hi[None, :, k]
    return out


Shape = tuple[FloatArray, NDArray[np.int32], float]


def _untouched_hulls(
    source: Source, hs: HullSet, touched: NDArray[np.bool_], budget: int
) -> list[Shape]:
    """The source's hulls that no broken cell touches, as shapes (within the budget)."""
    out: list[Shape] = []
    buffers = clip_buffers()
    pieces = list(source.hulls)
    for j in np.flatnonzero(~touched).tolist():
        if j >= len(pieces):
            continue
        v = np.ascontiguousarray(pieces[j].vertices - hs.ref)
        t = np.asarray(pieces[j].triangles, dtype=np.int64)
        rv, rt = kern.reduce_to_budget(v, t, budget, hs.eps, buffers)
        piece = (rv, rt.astype(np.int32))
        out.append((piece[0], piece[1], piece_volume(piece)))
    return out


def _shapes(
    source: Source,
    hs: HullSet,
    reg: Regions,
    touched: NDArray[np.bool_],
    parts: list[FragmentPart],
    fregs: list[IntArray],
    budget: int,
    direct: bool = False,
) -> list[list[Shape]]:
    """Per fragment, its shapes (vertices relative to ``ref``, triangles, volume)."""
    pos, tris, src, toff, voff = _concat_meshes(parts, hs.ref)
    tcell = np.ascontiguousarray(np.concatenate([p.triangle_cells for p in parts]), dtype=np.int64)
    freg_off = _offsets(np.array([len(r) for r in fregs], dtype=np.int64))
    freg = np.concatenate(fregs).astype(np.int64)
    simple = np.array([p.cell >= 0 and not p.merged for p in parts], dtype=np.bool_)
    extra = _extra_points(source, hs, reg, touched, parts, fregs, direct)
    reg_args = (reg.kind, reg.lo, reg.hi, reg.plane_off, reg.planes)
    hull_args = hs.kernel_args()

    fvol = np.array([p.volume for p in parts], dtype=np.float64)

    def run(f0: int, f1: int, part: int, of: int) -> tuple[Any, ...]:
        out: tuple[Any, ...] = kern.fragment_shapes(
            pos,
            tris,
            src,
            tcell,
            toff,
            voff,
            fvol,
            f0,
            f1,
            simple,
            freg_off,
            freg,
            reg_args,
            hull_args,
            touched,
            extra,
            budget,
            SINGLE_SHAPE_EXCESS,
            hs.eps,
            GUIDE_DIRECTIONS,
            direct,
            part,
            of,
        )
        return out

    out: list[list[Shape]] = [[] for _ in parts]
    units = _work_units(np.diff(toff), simple)
    shared: dict[int, list[tuple[int, Shape]]] = {f: [] for f, _, _, of in units if of > 1}
    for v, t, vo, to, frag, vol, slot in run_pulled(run, units):
        for i, (f, s) in enumerate(zip(frag.tolist(), slot.tolist(), strict=True)):
            shape = (v[vo[i] : vo[i + 1]], t[to[i] : to[i + 1]], float(vol[i]))
            if f in shared:
                shared[f].append((s, shape))
            else:
                out[f].append(shape)
    for f, rows in shared.items():  # in slot order, as one part would have made them
        out[f] = [shape for _, shape in sorted(rows, key=lambda row: row[0])]
    return out


#: Runs of fragments per engine thread in the shapes' kernel: the threads take them as
#: they become free, so fragments of uneven cost (concave ones get a shape per hull)
#: balance out.
UNITS_PER_THREAD = 4


def _work_units(weights: IntArray, simple: NDArray[np.bool_]) -> list[tuple[int, int, int, int]]:
    """``(f0, f1, part, parts)`` for the shapes' kernel: runs of fragments of about equal
    weight (triangles), and every fragment not within one cell that outweighs a thread's
    share (a local fracture's remainder) alone, its slots shared by every thread."""
    threads = engine_threads()
    total = int(weights.sum())
    heavy = [
        f
        for f in range(len(weights))
        if threads > 1 and not simple[f] and weights[f] * threads > total
    ]
    units: list[tuple[int, int, int, int]] = []
    lo = 0
    for f in [*heavy, len(weights)]:
        if f > lo:
            runs = split_weighted(weights[lo:f], parts=UNITS_PER_THREAD * threads)
            units += [(lo + a, lo + b, 0, 1) for a, b in runs]
        if f < len(weights):
            units += [(f, f + 1, part, threads) for part in range(threads)]
        lo = f + 1
    return units


def _concat_meshes(parts: list[FragmentPart], ref: FloatArray) -> tuple[Any, ...]:
    """All fragments' vertices (relative to ``ref``), triangles (indexing them), source
    triangles, triangle offsets and vertex offsets, concatenated."""
    voff = _offsets(np.array([len(p.mesh.positions) for p in parts], dtype=np.int64))
    toff = _offsets(np.array([p.mesh.triangle_count for p in parts], dtype=np.int64))
    pos = np.concatenate([p.mesh.positions for p in parts], dtype=np.float64)
    tris = np.concatenate([p.mesh.triangles for p in parts], dtype=np.int64)
    kern.shift_meshes(pos, ref, tris, toff, voff)
    src = np.concatenate([p.source_triangles for p in parts], dtype=np.int64)
    return pos, tris, src, toff, voff


def _offsets(counts: IntArray) -> IntArray:
    """CSR offsets of ``counts`` (a leading 0, then their running sums)."""
    off = np.zeros(len(counts) + 1, dtype=np.int64)
    np.cumsum(counts, out=off[1:])
    return off


#: Extra points as ``(fragment, local slot, point)`` arrays.
Corners = tuple[IntArray, IntArray, FloatArray]


def _no_corners() -> Corners:
    """No extra points."""
    return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros((0, 3))


def _extra_points(
    source: Source,
    hs: HullSet,
    reg: Regions,
    touched: NDArray[np.bool_],
    parts: list[FragmentPart],
    fregs: list[IntArray],
    direct: bool = False,
) -> tuple[IntArray, IntArray, FloatArray]:
    """The corners of each slot's ``K`` (region ∩ hull) that lie inside its fragment:
    no triangle of the fragment reaches them, yet the shape must: ``(offsets per
    fragment, local slot, point)``. For a fragment within its own cell these are the
    hull's own corners inside the source; for any other, every corner of ``K`` is
    tested."""
    owners = np.zeros(len(reg.kind), dtype=np.int64)
    for ids in fregs:
        owners[ids] += 1
    inner = _inner_corners(hs, reg, parts, owners)
    split = _split_corners(source, hs, reg, touched, parts, fregs, owners, direct)
    frag = np.concatenate([inner[0], split[0]])
    order = np.argsort(frag, kind="stable")  # each part is by fragment already
    off = _offsets(np.bincount(frag, minlength=len(parts)))
    slot = np.concatenate([inner[1], split[1]])[order]
    pts = np.concatenate([inner[2], split[2]])[order]
    return off, slot, np.ascontiguousarray(pts)


def _inner_corners(
    hs: HullSet, reg: Regions, parts: list[FragmentPart], owners: IntArray
) -> Corners:
    """The hulls' corners inside the source, for the simple fragments whose cell holds
    them (inside the fragment itself when its cell has other islands), by fragment then
    corner."""
    frags = np.flatnonzero([p.cell >= 0 and not p.merged for p in parts])
    if len(hs.inner_points) == 0 or len(frags) == 0:
        return _no_corners()
    cells = np.array([parts[f].cell for f in frags.tolist()], dtype=np.int64)
    group, point = _in_cells(hs, reg, cells)
    keep = np.ones(len(group), dtype=np.bool_)
    for g in np.unique(group[owners[cells[group]] > 1]).tolist():
        sel = np.flatnonzero(group == g)
        mesh = parts[int(frags[g])].mesh
        inner = hs.inner_points[point[sel]] + hs.ref
        keep[sel] = inside_surface(mesh.positions, mesh.triangles, inner)
    group, point = group[keep], point[keep]
    return frags[group], hs.inner_hull[point].astype(np.int64), hs.inner_points[point]


#: At most about this many (inner point, plane) products at once in :func:`_in_cells`
#: (the cells' planes are taken in runs of whole cells): small enough that OpenBLAS
#: does not start its threads (it does above 65536 * 4 multiply-adds; they spin on for
#: tens of ms after the product, taking a core from the engine's threads).
PRODUCTS_AT_ONCE = 1 << 15


def _in_cells(hs: HullSet, reg: Regions, cells: IntArray) -> tuple[IntArray, IntArray]:
    """The ``(index into cells, inner point)`` pairs whose point is within ``eps`` of the
    inner side of every plane of the cell, by cell then point. The point-plane products
    are numpy's ``points @ planes[:, :3].T`` for runs of cells at once (each element
    is the same as for one cell's planes alone), then ``- planes[:, 3] <= eps``."""
    counts = reg.plane_off[cells + 1] - reg.plane_off[cells]
    col_off = _offsets(counts)
    rows = np.repeat(reg.plane_off[cells] - col_off[:-1], counts) + np.arange(col_off[-1])
    planes = reg.planes[rows]
    width = max(1, PRODUCTS_AT_ONCE // len(hs.inner_points))
    groups: list[IntArray] = []
    points: list[IntArray] = []
    g0 = 0
    while g0 < len(cells):
        g1 = int(np.searchsorted(col_off, col_off[g0] + width, side="right")) - 1
        g1 = min(max(g1, g0 + 1), len(cells))
        run = planes[col_off[g0] : col_off[g1]]
        products = hs.inner_points @ run[:, :3].T
        bounds = np.ascontiguousarray(run[:, 3])
        g, p = kern.in_planes_pairs(products, bounds, col_off[g0 : g1 + 1] - col_off[g0], hs.eps)
        groups.append(g + g0)
        points.append(p)
        g0 = g1
    return np.concatenate(groups), np.concatenate(points)


def _split_corners(
    source: Source,
    hs: HullSet,
    reg: Regions,
    touched: NDArray[np.bool_],
    parts: list[FragmentPart],
    fregs: list[IntArray],
    owners: IntArray,
    direct: bool,
) -> Corners:
    """The corners of ``K`` inside the fragment for every slot of a fragment that is not
    within one cell (remainder parts, absorbed islands); none for the whole space when
    its hulls are taken as they are (``direct``). By fragment, then slot, then corner."""
    table = _split_slots(hs, reg, touched, parts, fregs, direct)
    if len(table) == 0:
        return _no_corners()
    kv, koff = _slot_vertices(hs, reg, table)
    slot_of = np.repeat(np.arange(len(table)), np.diff(koff))
    inside = np.zeros(len(kv), dtype=bool)
    shared = owners[table[slot_of, 2]] > 1
    if (~shared).any():
        inside[~shared] = inside_mesh(source, kv[~shared] + hs.ref)
    for f in np.unique(table[slot_of[shared], 0]).tolist():
        sel = shared & (table[slot_of, 0] == f)
        mesh = parts[f].mesh
        inside[sel] = inside_surface(mesh.positions, mesh.triangles, kv[sel] + hs.ref)
    idx = np.flatnonzero(inside)
    rows = table[slot_of[idx]]
    return rows[:, 0].copy(), rows[:, 3].copy(), kv[idx]


def _split_slots(
    hs: HullSet,
    reg: Regions,
    touched: NDArray[np.bool_],
    parts: list[FragmentPart],
    fregs: list[IntArray],
    direct: bool,
) -> IntArray:
    """The slots of the fragments not within one cell: rows ``(fragment, hull, region,
    local slot)``, by fragment, then local region, then hull."""
    n_hulls = hs.count
    tables = [np.zeros((0, 4), dtype=np.int64)]
    for f, part in enumerate(parts):
        if part.cell >= 0 and not part.merged:
            continue
        ids = fregs[f]
        kind = reg.kind[ids]
        overlap = _box_pairs(reg.lo[ids], reg.hi[ids], hs.lo, hs.hi)
        want = (kind == kern.OWN)[:, None] | ((kind == kern.SPLIT)[:, None] & touched[None])
        whole = (kind == kern.WHOLE)[:, None] & ~touched[None] & (not direct)
        rl, j = np.nonzero((want | whole) & overlap)
        tables.append(np.column_stack([np.full(len(j), f), j, ids[rl], rl * n_hulls + j]))
    return np.concatenate(tables).astype(np.int64)


def _slot_vertices(hs: HullSet, reg: Regions, slots: IntArray) -> tuple[FloatArray, IntArray]:
    """The vertices of every slot's ``K`` and their CSR offsets."""
    n = len(slots)
    split = split_weighted(np.ones(n, dtype=np.int64), min_total=64)
    offs = np.zeros(n + 1, dtype=np.int64)

    def run(s0: int, s1: int) -> FloatArray:
        local = np.zeros(n + 1, dtype=np.int64)
        v: FloatArray = kern.slot_vertices(
            slots,
            s0,
            s1,
            reg.cell,
            reg.cell_poly,
            hs.poly,
            reg.plane_off,
            reg.planes,
            hs.eps,
            local,
        )
        offs[s0 + 1 : s1 + 1] = local[s0 + 1 : s1 + 1]
        return v

    chunks = run_parts(run, split)
    shift = 0
    for (s0, s1), chunk in zip(split, chunks, strict=True):
        offs[s0 + 1 : s1 + 1] += shift
        shift += len(chunk)
    return (np.concatenate(chunks) if chunks else np.zeros((0, 3))), offs
