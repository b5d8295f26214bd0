"""Fast cutting path: nearest-site labels for whole triangles, only the triangles that
cross a broken cell's boundary are clipped (numba), and each cap (a cell face ∩ the mesh
volume) is built once from the clipped triangles' edges on that face and shared by both
sides. Every fragment is verified closed and the volumes are checked against the source;
anything inconsistent raises :class:`FastCutError` and the caller falls back to the
manifold3d path.
"""

from __future__ import annotations

import weakref
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cleave.engine._gc import paused
from cleave.engine._parallel import run_parts, split_even
from cleave.engine.cut import _cap_kernel as cap_kernel
from cleave.engine.cut import _cut_kernel as ck
from cleave.engine.cut import _walk_kernel as wk
from cleave.engine.cut.cavities import CavityError, attach_cavities
from cleave.engine.cut.walk import WalkError, triangulate_regions
from cleave.engine.islands.merge import RawIsland
from cleave.engine.islands.soup import SoupError, islands_from_soup
from cleave.engine.placement.cells import AlignedCells
from cleave.engine.source.inside import inside_mesh
from cleave.engine.source.surface import Source

FloatArray = NDArray[np.float64]


class FastCutError(Exception):
    """The fast path met a configuration it does not resolve; use the fallback.

    ``check`` names the check that failed (a short stable word, a label in ``/metrics``),
    the message says where (which triangle, which cell).
    """

    def __init__(self, check: str, detail: str) -> None:
        super().__init__(f"{check}: {detail}")
        self.check = check
        self.detail = detail


def cut(
    source: Source, cells: AlignedCells, broken: NDArray[np.bool_], uv_scale: float
) -> list[RawIsland]:
    """Every island of ``mesh ∩ cell`` for the broken cells, and of the remainder (what
    no broken cell takes), with render attributes."""
    with paused():
        return _cut(source, cells, broken, uv_scale)


def _soup(
    source: Source, cells: AlignedCells, broken: NDArray[np.bool_]
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_], NDArray[np.int64], FloatArray]:
    """The labelled triangle soup: per triangle its fragment label (cell, -1 remainder),
    source code (mesh triangle or face row), whether it is mesh surface, its key triple;
    and the key positions."""
    box = source.bounds
    ref = source.centre
    p = source.centred_positions()
    tris = source.triangles_int64()
    n = cells.count
    sites = np.ascontiguousarray(cells.sites - ref)
    rn = np.ascontiguousarray(cells.region_normals)
    rd = np.ascontiguousarray(cells.region_offsets - rn @ ref)
    lo = np.ascontiguousarray(cells.lo - ref)
    hi = np.ascontiguousarray(cells.hi - ref)
    rv = cells.region_vertices - ref
    mlo, mhi = box[0] - ref, box[1] - ref  # = p.min(axis=0), p.max(axis=0) exactly
    touch = np.all(hi >= mlo, axis=1) & np.all(lo <= mhi, axis=1)
    brk = np.ascontiguousarray(broken & touch)
    pn, pd, crow = canonical_planes(cells, rn, rd, ref)
    cfo = np.ascontiguousarray(cells.cell_face_offsets, dtype=np.int64)
    fnb = np.ascontiguousarray(cells.face_neighbors, dtype=np.int64)
    labels = np.empty(len(p), dtype=np.int64)
    run_parts(
        ck.vertex_labels,
        [(p, sites, i0, i1, rn, rd, cfo, fnb, pn, pd, labels) for i0, i1 in split_even(len(p))],
    )
    # the surface rows come in parts (one per thread), concatenated once below
    out = ck.cut_in_parts(
        p, tris, labels, pn, pd, crow, rn, rd, cfo, fnb, lo, hi, brk, rv.min(axis=0), rv.max(axis=0)
    )
    keys, kpos, s_lab, s_tri, s_key, e_tri, e_cell, e_gen, e_from, e_to, crossing, status = out
    if status != 0:
        raise FastCutError("polygon-buffer", "a clipped triangle exceeded the polygon buffer")
    # the remainder's part of every split triangle
    rem = wk.rem_regions(tris, labels, brk, keys, p, e_tri, e_gen, e_from, e_to, crossing)
    r_tri = rem[0]
    status, bad, lk_r, lo_r, rlo_r = _loops(rem[1:], kpos)
    if status != 0:
        raise FastCutError(
            "remainder-walk", f"triangle {int(r_tri[bad])}: {wk.WALK_ERRORS[int(status)]}"
        )
    # every cap of a broken cell, built once and given (reversed) to the other side
    kpos, faces, owner, gen, cap = _cap_regions(
        source, cells, brk, ref, keys, kpos, e_cell, e_gen, e_from, e_to
    )
    status, bad, lk_c, lo_c, rlo_c = _loops(cap, kpos)
    if status != 0:
        why = wk.WALK_ERRORS[int(status)]
        raise FastCutError(
            "cap-walk", f"cap of cell {int(owner[bad])} towards {int(gen[bad])}: {why}"
        )
    # one triangulation of all regions, the triangles handed to their fragments
    nl_r = len(lo_r) - 1
    loop_keys = np.concatenate([lk_r, lk_c])
    loop_off = np.concatenate([lo_r, lo_c[1:] + lo_r[-1]])
    region_loop_off = np.concatenate([rlo_r, rlo_c[1:] + nl_r])
    normals = np.concatenate([source.tri_normals[r_tri], cells.face_normals[faces]])
    try:
        tri, tri_off = triangulate_regions(loop_keys, loop_off, region_loop_off, kpos, normals)
    except WalkError as exc:
        raise FastCutError("triangulation", str(exc)) from exc
    n_r, n_c = len(r_tri), len(faces)
    other = (gen < n) & brk[np.minimum(gen, n - 1)]
    twin = _twin_rows(cells, faces)
    lab1 = np.concatenate([np.full(n_r, -1, dtype=np.int64), owner])
    code1 = np.concatenate([r_tri, faces])
    lab2 = np.concatenate([np.full(n_r, -2, dtype=np.int64), np.where(other, gen, -1)])
    code2 = np.concatenate([r_tri, np.where(other, twin, faces)])
    surface = np.concatenate([np.ones(n_r, dtype=bool), np.zeros(n_c, dtype=bool)])
    x_lab, x_code, x_key, x_mesh = wk.emit(tri, tri_off, lab1, code1, lab2, code2, surface)
    lab = np.concatenate([*s_lab, x_lab])
    fid = np.concatenate([*s_tri, x_code])
    mesh_flag = np.concatenate([np.ones(len(lab) - len(x_lab), dtype=bool), x_mesh])
    tk = np.concatenate([*s_key, x_key])
    return lab, fid, mesh_flag, tk, kpos + ref


def _cut(
    source: Source, cells: AlignedCells, broken: NDArray[np.bool_], uv_scale: float
) -> list[RawIsland]:
    lab, fid, mesh_flag, tk, kpos = _soup(source, cells, broken)
    try:
        islands = islands_from_soup(lab, fid, mesh_flag, tk, kpos, source, cells, uv_scale)
        islands = attach_cavities(islands, 1e-9 * abs(source.volume))
    except (SoupError, CavityError) as exc:
        raise FastCutError(
            "islands" if isinstance(exc, SoupError) else "cavities", str(exc)
        ) from exc
    total = sum(isl.piece.volume for isl in islands)
    if not abs(total - source.volume) <= 1e-9 * abs(source.volume):
        raise FastCutError(
            "volume", f"the pieces add up to {total!r}, the source has {source.volume!r}"
        )
    return islands


def canonical_planes(
    cells: AlignedCells, rn: FloatArray, rd: FloatArray, ref: FloatArray
) -> tuple[FloatArray, FloatArray, NDArray[np.int64]]:
    """Per face row, the plane both cells of the face use (the lower cell's, negated for
    the upper one; region faces: the region plane), relative to ``ref``; and the row of
    the lower cell (the plane's identity)."""
    lower, crow, reg, k = _plane_rows(cells)
    nrm = cells.face_normals
    off = cells.face_offsets - nrm @ ref
    pn = np.where(lower[:, None], nrm, -nrm[crow])
    pd = np.where(lower, off, -off[crow])
    pn[reg] = rn[k]
    pd[reg] = rd[k]
    return np.ascontiguousarray(pn), np.ascontiguousarray(pd), crow


def _plane_rows(cells: AlignedCells) -> tuple[NDArray[Any], ...]:
    """The alignment-free part of :func:`canonical_planes` (once per pattern): per face
    row whether its cell is the lower one, the row whose plane it uses, the region rows
    and their region planes."""
    hit: tuple[NDArray[Any], ...] | None = _topology(cells).get("planes")
    if hit is not None:
        return hit
    n = cells.count
    nb = cells.face_neighbors.astype(np.int64)
    owner = np.repeat(np.arange(n), np.diff(cells.cell_face_offsets))
    rows = np.arange(len(nb))
    inner = nb >= 0
    key_self = owner * n + np.where(inner, nb, 0)
    key_other = np.where(inner, nb, 0) * n + owner
    order = np.argsort(key_self)
    pos = np.searchsorted(key_self[order], key_other)
    pos = np.minimum(pos, len(order) - 1)
    partner = order[pos]
    ok = inner & (key_self[partner] == key_other)
    if not np.all(ok[inner]):
        raise FastCutError("pattern-twins", "the pattern has a face without its twin")
    lower = owner < np.where(inner, nb, n)
    crow = np.where(inner & ~lower, partner, rows).astype(np.int64)
    reg = ~inner
    out = (lower, crow, reg, -1 - nb[reg])
    _topology(cells)["planes"] = out
    return out


_TOPOLOGY: weakref.WeakKeyDictionary[Any, dict[str, Any]] = weakref.WeakKeyDictionary()


def _topology(cells: AlignedCells) -> dict[str, Any]:
    """The cache of alignment-free arrays of the pattern behind ``cells`` (a fresh one
    when the cells do not say which pattern they are)."""
    key = cells.pattern_cells
    if key is None:
        return {}
    found = _TOPOLOGY.get(key)
    if found is None:
        found = _TOPOLOGY[key] = {}
    return found


def _loops(descr: tuple[NDArray[Any], ...], kpos: FloatArray) -> tuple[Any, ...]:
    """:func:`_walk_kernel.walk` of the regions ``descr`` (corners, chains, inside)."""
    co, ck_, cp, eo, ef, et, bf, bt, ins = descr
    out: tuple[Any, ...] = wk.walk(co, ck_, cp, eo, ef, et, bf, bt, ins, kpos)
    return out


def _twin_rows(cells: AlignedCells, faces: NDArray[np.int64]) -> NDArray[np.int64]:
    """For the face rows ``faces`` of cells towards a neighbour cell, the row of that
    cell towards the owner (its last such row); ``faces`` themselves where none."""
    n = cells.count
    span = n + len(cells.region_normals) + 1
    cached = _topology(cells).get("twins")
    if cached is None:
        nb = cells.face_neighbors.astype(np.int64)
        owner = np.repeat(np.arange(n, dtype=np.int64), np.diff(cells.cell_face_offsets))
        gen = np.where(nb >= 0, nb, n + (-1 - nb))
        key = owner * span + gen
        order = np.argsort(key, kind="stable")
        cached = _topology(cells)["twins"] = (owner, gen, order, key[order])
    owner, gen, order, sk = cached
    want = gen[faces] * span + owner[faces]
    pos = np.searchsorted(sk, want, side="right") - 1
    ok = (pos >= 0) & (sk[np.maximum(pos, 0)] == want)
    return np.where(ok, order[np.maximum(pos, 0)], faces).astype(np.int64)


def _cap_regions(
    source: Source,
    cells: AlignedCells,
    brk: NDArray[np.bool_],
    ref: FloatArray,
    keys: NDArray[np.int64],
    kpos: FloatArray,
    e_cell: NDArray[np.int64],
    e_gen: NDArray[np.int64],
    e_from: NDArray[np.int64],
    e_to: NDArray[np.int64],
) -> tuple[
    FloatArray, NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], tuple[NDArray[Any], ...]
]:
    """The cap regions (face rows, their cells and generators, then their
    :func:`_walk_kernel.walk` inputs): every
    face of a broken cell that the lower cell of the face builds, with chain edges on it
    or (without) inside the mesh. The key positions gain one key per welded Voronoi
    vertex."""
    cvo = np.ascontiguousarray(cells.cell_vertex_offsets, dtype=np.int64)
    fvo = np.ascontiguousarray(cells.face_vertex_offsets, dtype=np.int64)
    fverts = np.ascontiguousarray(cells.face_vertices, dtype=np.int64)
    fo = np.ascontiguousarray(cells.cell_face_offsets, dtype=np.int64)
    verts = np.ascontiguousarray(cells.vertices)
    # one key per welded Voronoi vertex, appended to the key table in one go
    vkey, new_rows = cap_kernel.weld_keys(verts, cvo, brk, len(kpos))
    kpos = np.vstack([kpos, verts[new_rows] - ref])
    mlo, mhi = source.bounds[0] - ref, source.bounds[1] - ref
    fv_lo, fv_hi = cap_kernel.face_boxes(verts, fo, fvo, fverts, cvo)
    chained, e_lo, e_hi, order, query, owner, gen_all = cap_kernel.cap_faces(
        e_cell,
        e_gen,
        brk,
        fo,
        np.ascontiguousarray(cells.face_neighbors, dtype=np.int64),
        fv_lo,
        fv_hi,
        np.ascontiguousarray(ref, dtype=np.float64),
        np.ascontiguousarray(mlo, dtype=np.float64),
        np.ascontiguousarray(mhi, dtype=np.float64),
    )
    if len(query):
        query = query[inside_mesh(source, _face_centres(cells, query))]
    faces = np.concatenate([chained, query]).astype(np.int64)
    nq = len(query)
    zero = np.zeros(nq, dtype=np.int64)
    lo = np.concatenate([e_lo, zero])
    hi = np.concatenate([e_hi, zero])
    inside = np.concatenate([np.zeros(len(faces) - nq, dtype=bool), np.ones(nq, dtype=bool)])
    status, _, *descr = wk.cap_regions(
        faces,
        lo,
        hi,
        order,
        e_from,
        e_to,
        keys,
        owner,
        gen_all,
        fo,
        fvo,
        fverts,
        cvo,
        np.ascontiguousarray(verts - ref),
        vkey,
    )
    if status != 0:
        raise FastCutError("cap-faces", wk.WALK_ERRORS[int(status)])
    _ring_caps_inside(source, descr, inside, ref)
    return kpos, faces, owner[faces], gen_all[faces], (*descr, inside)


def _ring_caps_inside(
    source: Source, descr: list[NDArray[Any]], inside: NDArray[np.bool_], ref: FloatArray
) -> None:
    """For the caps whose chains are all closed rings off the face's boundary (a cavity
    or tunnel crossing the face inside it), whether the face's own polygon belongs to
    the cap (it then has holes): by the point-in-mesh test of its first corner (the
    surface does not reach the polygon). Written into ``inside``."""
    corner_off, _, corner_pos, edge_off, _, _, b_from, b_to = descr
    ends = np.concatenate([[0], np.cumsum((b_from >= 0) | (b_to >= 0))])[edge_off]
    rings = np.flatnonzero((np.diff(edge_off) > 0) & (np.diff(ends) == 0))
    if len(rings):
        inside[rings] = inside_mesh(source, corner_pos[corner_off[rings]] + ref)


def _face_centres(cells: AlignedCells, faces: NDArray[np.int64]) -> FloatArray:
    """Mean of each face's vertices (mesh coordinates), for the face rows ``faces``."""
    owner = np.searchsorted(cells.cell_face_offsets, faces, side="right") - 1
    fo = cells.face_vertex_offsets
    lens = (fo[faces + 1] - fo[faces]).astype(np.int64)
    starts = np.repeat(fo[faces].astype(np.int64) - np.cumsum(lens) + lens, lens)
    rows = starts + np.arange(int(lens.sum()))
    base = np.repeat(cells.cell_vertex_offsets[owner].astype(np.int64), lens)
    v = cells.vertices[base + cells.face_vertices[rows].astype(np.int64)]
    sums = np.add.reduceat(v, np.cumsum(lens) - lens, axis=0)
    return np.asarray(sums / lens[:, None])
