"""Repair policy: turn an imported mesh into a closed, consistently oriented 2-manifold.

1. Triangles with a repeated vertex and exact duplicate triangles are removed (no area).
2. The mesh is split into *sheets* (triangles connected across manifold edges; boundary
   and non-manifold edges separate sheets). Each sheet is wound consistently.
3. Every boundary loop of a sheet is filled with a cap (triangulated in its best-fit
   plane by manifold3d); cap triangles are marked ``generated``.
4. A sheet that encloses no volume (flat, zero thickness) cannot be fractured: it is
   dropped and reported; if nothing is left the mesh is refused.
5. Each closed sheet (*shell*) is oriented by nesting (:mod:`cleave.prep.nesting`): a
   shell inside an odd number of others bounds a cavity and faces inward, any other
   faces outward; only shells facing the wrong way are flipped. Shells that may cross
   (overlapping boxes, not proven nested) are united with manifold3d, each cavity
   subtracted from the shell around it, so cavities survive; the surviving triangles
   keep their attributes (interpolated on new intersection vertices), so the visible
   surface is kept.

A mesh that is already a closed, consistently wound 2-manifold whose shells face the way
their nesting says (a hollow mesh with inward cavity shells included) is returned
unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from cleave.errors import MeshError
from cleave.prep import topology as topo
from cleave.prep.load import RawMesh
from cleave.prep.nesting import Nesting, flat, nesting

#: Refuse meshes that fall apart into more sheets than this (triangle soups).
MAX_SHEETS = 10_000
#: Loops longer than this skip the O(n^2) simplicity check and go to manifold3d directly.
MAX_CHECKED_LOOP = 2000
#: A sheet is flat when |volume| <= FLAT_RELATIVE * (sheet bounding-box diagonal)^3.
FLAT_RELATIVE = 1e-7


@dataclass
class Repaired:
    """The repaired mesh (closed; shells outward, cavity shells inward) with attributes,
    the repairs made, and how many closed shells it has and how many bound cavities."""

    positions: NDArray[np.float64]
    triangles: NDArray[np.int64]
    corner_uvs: NDArray[np.float32] | None
    corner_normals: NDArray[np.float32]
    materials: NDArray[np.int32]
    generated: NDArray[np.bool_]
    material_names: tuple[str, ...]
    volume: float
    repairs: list[str] = field(default_factory=list)
    unchanged: bool = False
    shells: int = 1
    cavities: int = 0


@dataclass
class _Sheet:
    tri: NDArray[np.int64]  # indices into the source triangle arrays (-1 for caps)
    local: NDArray[np.int64]  # (n, 3) local vertex indices
    verts: NDArray[np.float64]  # (m, 3)
    cap_normals: NDArray[np.float64]  # (n, 3) face normal for caps (zeros for source)
    cap_material: NDArray[np.int32]  # material of cap triangles
    loops: int = 0
    global_ids: NDArray[np.int64] | None = None  # welded vertex of each local one (-1: new)
    volume: float = 0.0


def repair(mesh: RawMesh) -> Repaired:
    """Apply the repair policy to ``mesh``; raises :class:`MeshError` if it has no volume."""
    repairs: list[str] = []
    keep = _valid_triangles(mesh.triangles, repairs)
    tris = mesh.triangles[keep]
    table = topo.edge_table(tris)
    closed = bool(np.all(table.counts == 2))
    flips, conflicts = topo.orientation_flips(tris, table)
    if closed and keep.all() and not flips.any() and conflicts == 0:
        as_is = _as_is(mesh, tris, table)
        if as_is is not None:
            return as_is
    source = _Source(mesh, keep)
    count, labels = _sheet_labels(tris, table, conflicts, repairs)
    if flips.any():
        repairs.append(f"re-wound {int(np.count_nonzero(flips))} triangles consistently")
    tris = np.where(flips[:, None], tris[:, ::-1], tris)
    sheets = [
        _make_sheet(mesh, tris, source.materials, np.flatnonzero(labels == s)) for s in range(count)
    ]
    loops = sum(s.loops for s in sheets)
    if loops:
        caps = sum(len(s.tri) - int(np.count_nonzero(s.tri >= 0)) for s in sheets)
        repairs.append(f"filled {loops} holes (boundary loops) with {caps} generated triangles")
    solid = _solid_sheets(sheets, repairs)
    return _assemble(source, solid, repairs, _orient_by_nesting(solid, repairs))


def _as_is(mesh: RawMesh, tris: NDArray[np.int64], table: topo.EdgeTable) -> Repaired | None:
    """``mesh`` unchanged if its closed, consistently wound shells face the way their
    nesting says; None if some shell must be turned or may cross another."""
    valid = _valid_as_is(mesh.positions, tris, table)
    if valid is None:
        return None
    return Repaired(
        positions=mesh.positions,
        triangles=tris,
        corner_uvs=mesh.corner_uvs,
        corner_normals=mesh.corner_normals,
        materials=mesh.materials,
        generated=np.zeros(len(tris), bool),
        material_names=mesh.material_names,
        volume=topo.signed_volume(mesh.positions, tris),
        repairs=[],
        unchanged=True,
        shells=len(valid.depth),
        cavities=int(np.count_nonzero(~valid.outward)),
    )


def _sheet_labels(
    tris: NDArray[np.int64], table: topo.EdgeTable, conflicts: int, repairs: list[str]
) -> tuple[int, topo.IntArray]:
    """The number of sheets and each triangle's sheet; refuses triangle soups and
    non-orientable meshes."""
    nm = int(np.count_nonzero(table.non_manifold))
    if nm:
        repairs.append(f"split {nm} non-manifold edges into separate sheets")
    count, labels = topo.sheets(tris, table)
    if count > MAX_SHEETS:
        raise MeshError(
            f"the mesh falls apart into {count} separate sheets (over the limit of "
            f"{MAX_SHEETS}): it looks like a triangle soup, not a surface"
        )
    if conflicts:
        raise MeshError(
            f"the mesh is non-orientable ({conflicts} edges cannot be wound consistently)"
        )
    return count, labels


def _solid_sheets(sheets: list[_Sheet], repairs: list[str]) -> list[_Sheet]:
    """The sheets that enclose a volume (the flat ones dropped and reported); refuses a
    mesh with none."""
    solid = [s for s in sheets if not _is_flat(s)]
    flat = len(sheets) - len(solid)
    if not solid:
        raise MeshError(
            "the mesh encloses no volume: it is flat (zero thickness) or an open surface "
            "whose holes close onto itself, so it cannot be fractured"
        )
    if flat:
        dropped = [s for s in sheets if _is_flat(s)]
        reused = _reuse_dropped(dropped, solid)
        lost = sum(_source_area(s) for s in dropped)
        total = sum(_source_area(s) for s in sheets)
        n_dropped = sum(int(np.count_nonzero(s.tri >= 0)) for s in dropped)
        repairs.append(
            f"dropped {flat} flat parts that enclose no volume ({n_dropped} triangles, "
            f"{100 * lost / max(total, 1e-300):.2g} % of the surface area; {reused} of them "
            "coincide with hole caps, which keep their attributes as visible surface)"
        )
    return solid


class _Source:
    """Attribute look-up for source triangles (after removing invalid ones)."""

    def __init__(self, mesh: RawMesh, keep: NDArray[np.bool_]) -> None:
        self.mesh = mesh
        self.triangles = mesh.triangles[keep]
        self.uvs = None if mesh.corner_uvs is None else mesh.corner_uvs[keep]
        self.normals = mesh.corner_normals[keep]
        self.materials = mesh.materials[keep]


def _valid_triangles(tris: NDArray[np.int64], repairs: list[str]) -> NDArray[np.bool_]:
    repeated = (tris[:, 0] == tris[:, 1]) | (tris[:, 1] == tris[:, 2]) | (tris[:, 2] == tris[:, 0])
    keep = ~repeated
    st = np.sort(tris, axis=1)
    order = np.lexsort((st[:, 2], st[:, 1], st[:, 0]))
    ordered = st[order]
    repeat_of_prev = np.zeros(len(tris), bool)
    repeat_of_prev[1:] = np.all(ordered[1:] == ordered[:-1], axis=1)
    unique = np.ones(len(tris), bool)
    unique[order[repeat_of_prev]] = False
    duplicate = keep & ~unique
    keep &= unique
    if repeated.any():
        repairs.append(f"removed {int(repeated.sum())} degenerate triangles (repeated vertex)")
    if duplicate.any():
        repairs.append(f"removed {int(duplicate.sum())} duplicate triangles")
    return np.asarray(keep, dtype=np.bool_)


def _valid_as_is(
    positions: NDArray[np.float64], tris: NDArray[np.int64], table: topo.EdgeTable
) -> Nesting | None:
    """The nesting of a closed, consistently wound mesh's shells if every shell already
    faces the way its nesting says and none may cross another; otherwise ``None``."""
    count, labels = topo.sheets(tris, table)
    if count == 1:
        return flat(1) if topo.signed_volume(positions, tris) > 0 else None
    rows = np.argsort(labels, kind="stable")
    ends = np.cumsum(np.bincount(labels, minlength=count))[:-1]
    shells = [(positions, tris[r]) for r in np.split(rows, ends)]
    nest = nesting(shells)
    if nest is None or nest.unresolved:
        return None
    outward = topo.shell_volumes(positions, tris, labels, count) > 0
    return nest if np.array_equal(outward, nest.outward) else None


def _orient_by_nesting(sheets: list[_Sheet], repairs: list[str]) -> Nesting:
    """Flip the sheets that face against their nesting (inward at an even depth,
    outward at an odd one) and say so; the nesting (every sheet outward and side by
    side when there are too many overlapping boxes to tell)."""
    nest = nesting([(s.verts, s.local) for s in sheets])
    if nest is None:
        nest = flat(len(sheets))
        repairs.append(
            f"nesting not determined ({len(sheets)} parts with too many overlapping "
            "boxes): every part is treated as solid, facing outward"
        )
    outward = nest.outward
    turned_out = turned_in = 0
    for s, out in zip(sheets, outward.tolist(), strict=True):
        if (s.volume > 0) != out:
            s.local = s.local[:, ::-1].copy()
            s.cap_normals = -s.cap_normals
            s.volume = -s.volume
            turned_out += int(out)
            turned_in += int(not out)
    if turned_out:
        repairs.append(f"turned {turned_out} inside-out parts outward")
    if turned_in:
        repairs.append(
            f"turned {turned_in} inside-out cavity shells inward (each lies inside an "
            "odd number of shells, so it bounds a cavity)"
        )
    return nest


def _make_sheet(
    mesh: RawMesh,
    tris: NDArray[np.int64],
    materials: NDArray[np.int32],
    members: NDArray[np.int64],
) -> _Sheet:
    """The sheet of triangles ``members`` (rows of ``tris``) with its holes capped."""
    sub = tris[members]
    used, local = np.unique(sub, return_inverse=True)
    local = local.reshape(-1, 3)
    verts = mesh.positions[used]
    loops = topo.boundary_loops(local)
    cap_tris: list[NDArray[np.int64]] = []
    cap_normals: list[NDArray[np.float64]] = []
    cap_mats: list[NDArray[np.int32]] = []
    extra: list[NDArray[np.float64]] = []
    next_vertex = len(verts)
    material = materials[members[0]] if len(members) else np.int32(0)
    for loop in loops:
        tri, normal, new_pts = _fill_loop(verts, loop, next_vertex)
        next_vertex += len(new_pts)
        extra.append(new_pts)
        cap_tris.append(tri)
        cap_normals.append(np.repeat(normal[None], len(tri), axis=0))
        cap_mats.append(np.full(len(tri), material, np.int32))
    all_local = np.concatenate([local, *cap_tris]) if cap_tris else local
    all_verts = np.concatenate([verts, *extra]) if extra else verts
    n_caps = len(all_local) - len(local)
    sheet = _Sheet(
        tri=np.concatenate([members, -np.ones(n_caps, np.int64)]),
        local=all_local,
        verts=all_verts,
        cap_normals=np.concatenate([np.zeros((len(local), 3)), *cap_normals])
        if cap_normals
        else np.zeros((len(local), 3)),
        cap_material=np.concatenate([np.zeros(len(local), np.int32), *cap_mats])
        if cap_mats
        else np.zeros(len(local), np.int32),
        loops=len(loops),
        global_ids=np.concatenate([used, -np.ones(len(all_verts) - len(verts), np.int64)]),
    )
    sheet.volume = topo.signed_volume(sheet.verts, sheet.local)
    return sheet


def _fill_loop(
    verts: NDArray[np.float64], loop: NDArray[np.int64], next_vertex: int
) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
    """Cap one boundary loop. Returns (triangles, cap normal, new vertices).

    The cap runs opposite to the loop's half-edges so it closes the surface consistently.
    A planar triangulation (manifold3d) is used when the loop projects to a simple polygon
    in its best-fit plane (or is too long to check); otherwise a fan around the loop
    centroid (one new vertex).
    """
    import manifold3d

    ring = loop[::-1]
    pts = verts[ring]
    normal = _newell_normal(pts)
    if len(ring) == 3:
        return ring[None, :].astype(np.int64), normal, np.zeros((0, 3))
    u, v = _plane_basis(normal)
    centred = pts - pts.mean(axis=0)
    flat = np.stack([centred @ u, centred @ v], axis=1)
    if len(ring) > MAX_CHECKED_LOOP or _is_simple_polygon(flat):
        tri = np.asarray(manifold3d.triangulate([flat]), dtype=np.int64)
        if len(tri) == len(ring) - 2:
            return ring[tri], normal, np.zeros((0, 3))
    centre = pts.mean(axis=0)
    idx = np.arange(len(ring))
    fan = np.stack([ring[idx], ring[(idx + 1) % len(ring)], np.full(len(ring), next_vertex)], 1)
    return fan.astype(np.int64), normal, centre[None, :]


def _newell_normal(pts: NDArray[np.float64]) -> NDArray[np.float64]:
    nxt = np.roll(pts, -1, axis=0)
    n = np.array(
        [
            np.sum((pts[:, 1] - nxt[:, 1]) * (pts[:, 2] + nxt[:, 2])),
            np.sum((pts[:, 2] - nxt[:, 2]) * (pts[:, 0] + nxt[:, 0])),
            np.sum((pts[:, 0] - nxt[:, 0]) * (pts[:, 1] + nxt[:, 1])),
        ]
    )
    length = np.linalg.norm(n)
    return n / length if length > 0 else np.array([0.0, 0.0, 1.0])


def _plane_basis(normal: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(normal, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(normal, u)


def _is_simple_polygon(p: NDArray[np.float64]) -> bool:
    """True if the closed 2-D polyline ``p`` has no self-crossings and is wound CCW."""
    n = len(p)
    area = 0.5 * float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))
    if area <= 0:
        return False
    a, b = p, np.roll(p, -1, axis=0)
    if len(np.unique(p, axis=0)) != n:
        return False

    def orient(
        o: NDArray[np.float64], q: NDArray[np.float64], r: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        return (q[..., 0] - o[..., 0]) * (r[..., 1] - o[..., 1]) - (q[..., 1] - o[..., 1]) * (
            r[..., 0] - o[..., 0]
        )

    i, j = np.triu_indices(n, k=2)
    adjacent = (i == 0) & (j == n - 1)
    i, j = i[~adjacent], j[~adjacent]
    if len(i) == 0:
        return True
    o1 = orient(a[i], b[i], a[j])
    o2 = orient(a[i], b[i], b[j])
    o3 = orient(a[j], b[j], a[i])
    o4 = orient(a[j], b[j], b[i])
    crossing = (o1 * o2 < 0) & (o3 * o4 < 0)
    return not bool(crossing.any())


def _reuse_dropped(dropped: list[_Sheet], solid: list[_Sheet]) -> int:
    """Give cap triangles that coincide with a dropped source triangle its identity.

    Such a cap replaces visible surface (a triangle split off at non-manifold edges), so
    it takes the source triangle's attributes and is not marked generated. Returns the
    number of source triangles reused.
    """
    wanted: dict[tuple[int, ...], int] = {}
    for s in dropped:
        assert s.global_ids is not None
        for t, tri in zip(s.tri.tolist(), s.local, strict=True):
            if t >= 0:
                wanted.setdefault(tuple(sorted(s.global_ids[tri].tolist())), t)
    reused: set[int] = set()
    for s in solid:
        assert s.global_ids is not None
        for row in np.flatnonzero(s.tri < 0):
            key = tuple(sorted(s.global_ids[s.local[row]].tolist()))
            t = wanted.get(key) if -1 not in key else None
            if t is not None:
                s.tri[row] = t
                reused.add(t)
    return len(reused)


def _source_area(sheet: _Sheet) -> float:
    p = sheet.verts[sheet.local[sheet.tri >= 0]]
    return float(np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum() / 2)


def _is_flat(sheet: _Sheet) -> bool:
    diag = float(np.linalg.norm(np.ptp(sheet.verts, axis=0)))
    return abs(sheet.volume) <= FLAT_RELATIVE * diag**3


def _assemble(source: _Source, sheets: list[_Sheet], repairs: list[str], nest: Nesting) -> Repaired:
    """Concatenate sheets; unite them with manifold3d (keeping the cavities) when they
    may cross."""
    from cleave.prep import union

    offsets = np.cumsum([0] + [len(s.verts) for s in sheets])
    positions = np.concatenate([s.verts for s in sheets])
    triangles = np.concatenate([s.local + o for s, o in zip(sheets, offsets[:-1], strict=True)])
    origin = np.concatenate([s.tri for s in sheets])
    cap_normals = np.concatenate([s.cap_normals for s in sheets])
    cap_material = np.concatenate([s.cap_material for s in sheets])
    vertex_ids = np.concatenate([s.global_ids for s in sheets if s.global_ids is not None])
    attrs = _attributes(source, triangles, vertex_ids, origin, cap_normals, cap_material)
    cavities = int(np.count_nonzero(~nest.outward))
    shells = len(sheets)
    if len(sheets) > 1 and nest.unresolved:
        result = union.unite_overlapping(positions, triangles, offsets, attrs, nest)
        if result is not None:
            positions, triangles, attrs = result
            kept = f" (around {cavities} cavities)" if cavities else ""
            repairs.append(f"united {len(sheets)} overlapping parts into one volume{kept}")
            shells, cavities = _count_shells(positions, triangles)
    uvs, normals, materials, generated = attrs
    volume = topo.signed_volume(positions, triangles)
    return Repaired(
        positions=positions,
        triangles=triangles,
        corner_uvs=uvs,
        corner_normals=normals,
        materials=materials,
        generated=generated,
        material_names=source.mesh.material_names,
        volume=volume,
        repairs=repairs,
        shells=shells,
        cavities=cavities,
    )


def _count_shells(positions: NDArray[np.float64], triangles: NDArray[np.int64]) -> tuple[int, int]:
    """Closed shells of a united surface, and how many of them face inward (cavities)."""
    count, labels = topo.sheets(triangles)
    inward = topo.shell_volumes(positions, triangles, labels, count) < 0
    return count, int(np.count_nonzero(inward))


Attributes = tuple[
    NDArray[np.float32] | None, NDArray[np.float32], NDArray[np.int32], NDArray[np.bool_]
]


def _attributes(
    source: _Source,
    triangles: NDArray[np.int64],
    vertex_ids: NDArray[np.int64],
    origin: NDArray[np.int64],
    cap_normals: NDArray[np.float64],
    cap_material: NDArray[np.int32],
) -> Attributes:
    """Corner attributes of the sheet triangles (flipped sheets reorder corners).

    ``vertex_ids`` maps each assembled vertex to its welded source vertex (-1: new).
    """
    generated = origin < 0
    src = np.maximum(origin, 0)
    tri_src = source.triangles[src]
    # Map each corner to the source corner with the same welded vertex.
    corner_ids = vertex_ids[triangles]
    match = np.argmax(corner_ids[:, :, None] == tri_src[:, None, :], axis=2)
    rows = np.arange(len(triangles))[:, None]
    normals = source.normals[src][rows, match]
    normals = np.where(generated[:, None, None], cap_normals[:, None, :], normals)
    uvs = None
    if source.uvs is not None:
        uvs = source.uvs[src][rows, match]
        uvs = np.where(generated[:, None, None], np.float32(0), uvs)
    materials = np.where(generated, cap_material, source.materials[src]).astype(np.int32)
    return (
        None if uvs is None else uvs.astype(np.float32),
        normals.astype(np.float32),
        materials,
        generated,
    )
