"""Fast cutting path: nearest-site labels for whole triangles, only the triangles that
cross a broken cell's boundary are clipped (numba), and each cap (a cell face ∩ the mesh
volume) is built once from the clipped triangles' edges on that face and shared by both
sides. Every fragment is verified closed and the volumes are checked against the source;
anything inconsistent raises :class:`FastCutError` and the caller falls back to the
manifold3d path.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from cleave.engine import _cut_kernel as ck
from cleave.engine._gc import paused
from cleave.engine._walk import BatchTriangulator, WalkError, region_loops
from cleave.engine.cells import AlignedCells
from cleave.engine.inside import inside_mesh
from cleave.engine.islands import RawIsland
from cleave.engine.soup import SoupError, islands_from_soup
from cleave.engine.source import Source

FloatArray = NDArray[np.float64]


class FastCutError(Exception):
    """The fast path met a configuration it does not resolve; use the fallback."""


def cut(
    source: Source, cells: AlignedCells, broken: NDArray[np.bool_], uv_scale: float
) -> list[RawIsland]:
    """Every island of ``mesh ∩ cell`` for the broken cells, and of the remainder (what
    no broken cell takes), with render attributes."""
    with paused():
        return _cut(source, cells, broken, uv_scale)


def _cut(
    source: Source, cells: AlignedCells, broken: NDArray[np.bool_], uv_scale: float
) -> list[RawIsland]:
    surf = source.surface
    box = source.bounds
    ref = 0.5 * (box[0] + box[1])
    p = np.ascontiguousarray(surf.positions - ref)
    tris = np.ascontiguousarray(surf.triangles, dtype=np.int64)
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
    cand = ck.site_candidates(p, sites, cfo, fnb)
    labels = ck.vertex_labels(p, cand, rn, rd, cfo, fnb, pn, pd)
    out = ck.cut_triangles(
        p, tris, labels, pn, pd, crow, rn, rd, cfo, fnb, lo, hi, brk, rv.min(axis=0), rv.max(axis=0)
    )
    keys, kpos, s_lab, s_tri, s_key, e_tri, e_cell, e_gen, e_from, e_to, crossing, status = out
    if status != 0:
        raise FastCutError("a clipped triangle exceeded the polygon buffer")
    builder = _Builder(keys, kpos, n, cells, brk, labels, tris)
    builder.tri_normals = source.tri_normals
    builder.rem_pieces(p, e_tri, e_cell, e_gen, e_from, e_to, crossing)
    builder.caps(source, p, ref, e_cell, e_gen, e_from, e_to)
    builder.flush()
    lab = np.concatenate([s_lab, *builder.t_lab])
    fid = np.concatenate([s_tri, *builder.t_code])
    mesh_flag = np.concatenate([np.ones(len(s_lab), dtype=bool), *builder.t_mesh])
    tk = np.concatenate([s_key, *builder.t_key])
    kpos = builder.kpos + ref
    try:
        islands = islands_from_soup(lab, fid, mesh_flag, tk, kpos, source, cells, uv_scale)
    except SoupError as exc:
        raise FastCutError(str(exc)) from exc
    total = sum(isl.piece.volume for isl in islands)
    if not abs(total - source.volume) <= 1e-9 * abs(source.volume):
        raise FastCutError(f"volume mismatch {total!r} vs {source.volume!r}")
    return islands


def canonical_planes(
    cells: AlignedCells, rn: FloatArray, rd: FloatArray, ref: FloatArray
) -> tuple[FloatArray, FloatArray, NDArray[np.int64]]:
    """Per face row, the plane both cells of the face use (the lower cell's, negated for
    the upper one; region faces: the region plane), relative to ``ref``; and the row of
    the lower cell (the plane's identity)."""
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
        raise FastCutError("the pattern has a face without its twin")
    lower = owner < np.where(inner, nb, n)
    crow = np.where(inner & ~lower, partner, rows)
    nrm = cells.face_normals
    off = cells.face_offsets - nrm @ ref
    pn = np.where(lower[:, None], nrm, -nrm[crow])
    pd = np.where(lower, off, -off[crow])
    reg = ~inner
    k = -1 - nb[reg]
    pn[reg] = rn[k]
    pd[reg] = rd[k]
    return np.ascontiguousarray(pn), np.ascontiguousarray(pd), crow.astype(np.int64)


class _Builder:
    """Collects the extra (non-whole) triangles: remainder parts and caps."""

    def __init__(
        self,
        keys: NDArray[np.int64],
        kpos: FloatArray,
        n: int,
        cells: AlignedCells,
        broken: NDArray[np.bool_],
        labels: NDArray[np.int64],
        tris: NDArray[np.int64],
    ) -> None:
        self.keys = keys
        self.kpos_list: list[FloatArray] = [kpos]
        self.kpos = kpos
        self.n_keys = len(keys)
        self.extra: dict[tuple[int, ...], int] = {}
        self.n = n
        self.cells = cells
        self.broken = broken
        self.labels = labels
        self.tris = tris
        self.t_lab: list[NDArray[np.int64]] = [np.zeros(0, dtype=np.int64)]
        self.t_code: list[NDArray[np.int64]] = [np.zeros(0, dtype=np.int64)]
        self.t_key: list[NDArray[np.int64]] = [np.zeros((0, 3), dtype=np.int64)]
        self.t_mesh: list[NDArray[np.bool_]] = [np.zeros(0, dtype=bool)]
        self.batch = BatchTriangulator()
        self.tri_normals: FloatArray = np.zeros((0, 3))
        self.pending: list[tuple[str, int, int, int]] = []
        self.pending_rows: list[int] = []

    def _rem_side(self, g: int) -> bool:
        return g >= self.n or not bool(self.broken[g])

    def add(self, label: int, code: int, tri: NDArray[np.int64], flip: bool) -> None:
        if len(tri) == 0:
            return
        self.t_lab.append(np.full(len(tri), label, dtype=np.int64))
        self.t_code.append(np.full(len(tri), code, dtype=np.int64))
        self.t_key.append(tri[:, [0, 2, 1]] if flip else tri)
        self.t_mesh.append(np.zeros(len(tri), dtype=bool))

    def key_id(self, key: tuple[int, ...], pos: FloatArray) -> int:
        kid = self.extra.get(key)
        if kid is None:
            kid = self.n_keys + len(self.extra)
            self.extra[key] = kid
            self.kpos_list.append(pos[None, :])
        return kid

    def finish_keys(self) -> None:
        if len(self.kpos_list) > 1:
            self.kpos = np.vstack(self.kpos_list)
            self.kpos_list = [self.kpos]

    def rem_pieces(
        self,
        p: FloatArray,
        e_tri: NDArray[np.int64],
        e_cell: NDArray[np.int64],
        e_gen: NDArray[np.int64],
        e_from: NDArray[np.int64],
        e_to: NDArray[np.int64],
        crossing: NDArray[np.bool_],
    ) -> None:
        """The remainder's part of every split triangle."""
        n = self.n
        rem_edge = (e_gen >= n) | ~self.broken[np.minimum(e_gen, n - 1)]
        lab = self.labels
        tris = self.tris
        vert_rem = (lab < 0) | ~self.broken[np.maximum(lab, 0)]
        tri_rem_vertex: NDArray[np.bool_] = np.asarray(vert_rem[tris].any(axis=1))
        rows_all = np.flatnonzero(rem_edge)
        rows_all = rows_all[np.argsort(e_tri[rows_all], kind="stable")]
        et = e_tri[rows_all]
        ef = e_from[rows_all]
        eo = e_to[rows_all]
        # the triangle edge (0, 1, 2) each type-1 end point lies on, -1 otherwise
        tv = tris[et]
        edge_of_pt = []
        for end in (ef, eo):
            kk = self.keys[end]
            lo_k, hi_k = kk[:, 1], kk[:, 2]
            which = np.full(len(end), -1, dtype=np.int64)
            for j in range(3):
                u, w = tv[:, j], tv[:, (j + 1) % 3]
                hit = (kk[:, 0] == 1) & (np.minimum(u, w) == lo_k) & (np.maximum(u, w) == hi_k)
                which[hit] = j
            edge_of_pt.append(which)
        span: dict[int, tuple[int, int]] = {}
        if len(et):
            starts = np.flatnonzero(np.r_[True, et[1:] != et[:-1]])
            ends = np.r_[starts[1:], len(et)]
            span = {int(et[a]): (int(a), int(b)) for a, b in zip(starts, ends, strict=True)}
        todo = set(span) | set(np.flatnonzero(crossing & tri_rem_vertex).tolist())
        ef_l, eo_l = ef.tolist(), eo.tolist()
        wf_l, wo_l = edge_of_pt[0].tolist(), edge_of_pt[1].tolist()
        normals = self.tri_normals
        for t in sorted(todo):
            s0, s1 = span.get(t, (0, 0))
            corner = tris[t].tolist()
            bedge: dict[int, int] = {}
            for r in range(s0, s1):
                if wf_l[r] >= 0:
                    bedge[ef_l[r]] = wf_l[r]
                if wo_l[r] >= 0:
                    bedge[eo_l[r]] = wo_l[r]
            try:
                loops = region_loops(
                    corner,
                    p[corner],
                    ef_l[s0:s1],
                    eo_l[s0:s1],
                    bedge,
                    self.kpos,
                    bool(tri_rem_vertex[t]),
                )
            except WalkError as exc:
                raise FastCutError(f"triangle {t}: {exc}") from exc
            self.pending.append(("s", t, 0, 0))
            self.batch.add(loops, self.kpos, normals[t])

    def add_surface(self, t: int, tri: NDArray[np.int64]) -> None:
        if len(tri) == 0:
            return
        self.t_lab.append(np.full(len(tri), -1, dtype=np.int64))
        self.t_code.append(np.full(len(tri), t, dtype=np.int64))
        self.t_key.append(tri)
        self.t_mesh.append(np.ones(len(tri), dtype=bool))

    def _cell_info(
        self, c: int, ref: FloatArray
    ) -> tuple[FloatArray, list[int], list[set[int]], list[int]]:
        """Cell ``c``'s vertices (relative to ``ref``), face generators, vertex generator
        sets and vertex key IDs (``-1`` for a vertex of degree > 3)."""
        got = self._cells.get(c)
        if got is not None:
            return got
        cells = self.cells
        n = self.n
        vo, fo = cells.cell_vertex_offsets, cells.cell_face_offsets
        verts = cells.vertices[vo[c] : vo[c + 1]] - ref
        nb = cells.face_neighbors[fo[c] : fo[c + 1]].tolist()
        gens = [g if g >= 0 else n + (-1 - g) for g in nb]
        vgen: list[set[int]] = [{c} for _ in range(len(verts))]
        for fi, face in enumerate(cells.cell_faces(c)):
            for v in face.tolist():
                vgen[v].add(gens[fi])
        vkey = self._weld[vo[c] : vo[c + 1]].tolist()
        info = (verts, gens, vgen, vkey)
        self._cells[c] = info
        return info

    def caps(
        self,
        source: Source,
        p: FloatArray,
        ref: FloatArray,
        e_cell: NDArray[np.int64],
        e_gen: NDArray[np.int64],
        e_from: NDArray[np.int64],
        e_to: NDArray[np.int64],
    ) -> None:
        """Every cap of a broken cell, built once and given (reversed) to the other side."""
        cells = self.cells
        n = self.n
        self._cells: dict[int, tuple[FloatArray, list[int], list[set[int]], list[int]]] = {}
        weld = _weld_vertices(cells, self.broken)
        # one key per welded Voronoi vertex, appended to the key table in one go
        used = weld >= 0
        _, first, compact = np.unique(weld[used], return_index=True, return_inverse=True)
        ids = np.full(len(weld), -1, dtype=np.int64)
        ids[used] = len(self.kpos) + compact.reshape(-1)
        self.kpos = np.vstack([self.kpos, cells.vertices[np.flatnonzero(used)[first]] - ref])
        self.kpos_list = [self.kpos]
        self._weld = ids
        span = n + len(cells.region_normals) + 1
        gkey = e_cell * span + e_gen
        order = np.argsort(gkey, kind="stable")
        gs = gkey[order]
        groups: dict[int, tuple[int, int]] = {}
        if len(gs):
            starts = np.flatnonzero(np.r_[True, gs[1:] != gs[:-1]])
            ends = np.r_[starts[1:], len(gs)]
            groups = {int(gs[a]): (int(a), int(b)) for a, b in zip(starts, ends, strict=True)}
        fo = cells.cell_face_offsets
        nbr = cells.face_neighbors
        owner = np.repeat(np.arange(n), np.diff(fo))
        gen_all = np.where(nbr >= 0, nbr, n + (-1 - nbr)).astype(np.int64)
        owner_l, gen_l = owner.tolist(), gen_all.tolist()
        row_of = dict(zip(zip(owner_l, gen_l, strict=True), range(len(owner_l)), strict=True))
        mlo, mhi = source.bounds[0] - ref, source.bounds[1] - ref
        fv_lo, fv_hi = _face_boxes(cells)
        touch = np.all(fv_hi - ref >= mlo, axis=1) & np.all(fv_lo - ref <= mhi, axis=1)
        brk = self.broken
        other_broken = (gen_all < n) & brk[np.minimum(gen_all, n - 1)]
        todo = brk[owner] & ~(other_broken & (gen_all < owner))  # lower cell builds a cap
        queries: list[int] = []
        for f in np.flatnonzero(todo).tolist():
            c = owner_l[f]
            g = gen_l[f]
            grp = groups.get(c * span + g)
            if grp is None:
                if touch[f]:
                    queries.append(f)
                continue
            rows = order[grp[0] : grp[1]]
            self._cap(c, g, f, ref, e_from[rows], e_to[rows], row_of, False)
        self.finish_keys()
        if queries:
            pts = _face_centres(cells, np.asarray(queries, dtype=np.int64))
            inside = inside_mesh(source, pts)
            empty = np.zeros(0, dtype=np.int64)
            for f, ins in zip(queries, inside.tolist(), strict=True):
                if ins:
                    self._cap(owner_l[f], gen_l[f], f, ref, empty, empty, row_of, True)
        self.finish_keys()

    def _cap(
        self,
        c: int,
        g: int,
        f: int,
        ref: FloatArray,
        cf: NDArray[np.int64],
        ct: NDArray[np.int64],
        row_of: dict[tuple[int, int], int],
        inside: bool,
    ) -> None:
        n = self.n
        verts, _, vgen, vkey = self._cell_info(c, ref)
        self.finish_keys()
        fo = self.cells.face_vertex_offsets
        idx = self.cells.face_vertices[fo[f] : fo[f + 1]].tolist()
        corner = [vkey[v] for v in idx]
        m = len(idx)
        # polygon edge i (idx[i] -> idx[i+1]) lies on the face of the one generator its
        # corners share besides c and g
        edge_of: dict[int, int] = {}
        for i in range(m):
            common = (vgen[idx[i]] & vgen[idx[(i + 1) % m]]) - {c, g}
            if len(common) != 1:
                raise FastCutError("a face edge without a unique neighbour face")
            edge_of[next(iter(common))] = i
        bedge: dict[int, int] = {}
        if len(cf):
            ends = np.unique(np.concatenate([cf, ct]))
            kk = self.keys[ends]
            t2 = kk[:, 0] == 2
            for k, row in zip(ends[t2].tolist(), kk[t2].tolist(), strict=True):
                trip = row[2:]
                if c in trip and g in trip:
                    h = trip[0] + trip[1] + trip[2] - c - g
                    e = edge_of.get(h)
                    if e is not None:
                        bedge[k] = e
        try:
            loops = region_loops(
                corner, verts[idx], cf.tolist(), ct.tolist(), bedge, self.kpos, inside
            )
        except WalkError as exc:
            raise FastCutError(f"cap of cell {c} towards {g}: {exc}") from exc
        other = row_of[(g, c)] if g < n and self.broken[g] else -1
        self.pending.append(("c", c, g, f if other < 0 else other))
        self.pending_rows.append(f)
        self.batch.add(loops, self.kpos, self.cells.face_normals[f])

    def flush(self) -> None:
        """Triangulate every queued region and hand the triangles to their fragments."""
        try:
            results = self.batch.run()
        except WalkError as exc:
            raise FastCutError(str(exc)) from exc
        n = self.n
        rows = iter(self.pending_rows)
        for (kind, a, g, code), tri in zip(self.pending, results, strict=True):
            if kind == "s":
                self.add_surface(a, tri)
                continue
            f = next(rows)
            self.add(a, f, tri, False)
            if g < n and self.broken[g]:
                self.add(g, code, tri, True)
            else:
                self.add(-1, f, tri, True)

    def cells_normal(self, f: int) -> FloatArray:
        return np.asarray(self.cells.face_normals[f])


def _weld_vertices(cells: AlignedCells, broken: NDArray[np.bool_]) -> NDArray[np.int64]:
    """One ID per Voronoi vertex: the broken cells' copies of a vertex (equal to rounding)
    share it; other rows get -1."""
    vo = cells.cell_vertex_offsets
    owner = np.repeat(np.arange(cells.count), np.diff(vo))
    rows = np.flatnonzero(broken[owner])
    out = np.full(len(owner), -1, dtype=np.int64)
    if len(rows) == 0:
        return out
    pts = cells.vertices[rows]
    size = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
    pairs = cKDTree(pts).query_pairs(1e-9 * max(size, 1e-300), output_type="ndarray")
    m = len(rows)
    graph = coo_matrix(
        (np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])), shape=(m, m)
    )
    _, comp = connected_components(graph, directed=False)
    # every row's ID: the lowest row of its component
    low = np.full(m, m, dtype=np.int64)
    np.minimum.at(low, comp, np.arange(m))
    parent = low[comp]
    out[rows] = parent
    return out


def _face_boxes(cells: AlignedCells) -> tuple[FloatArray, FloatArray]:
    """Bounding box of every face polygon."""
    owner = np.repeat(np.arange(cells.count), np.diff(cells.cell_face_offsets))
    lens = np.diff(cells.face_vertex_offsets)
    base = np.repeat(cells.cell_vertex_offsets[owner], lens)
    pts = cells.vertices[cells.face_vertices.astype(np.int64) + base]
    st = cells.face_vertex_offsets[:-1]
    return np.minimum.reduceat(pts, st), np.maximum.reduceat(pts, st)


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
