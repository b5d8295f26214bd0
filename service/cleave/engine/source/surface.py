"""What a fracture cuts: a closed surface with render attributes, from a prepared mesh
or from a fragment of an earlier fracture (repeated fracture, no offline preparation)."""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cleave.engine.attributes.uv import planar_uvs
from cleave.errors import FractureError
from cleave.prep.materials import INTERIOR_NAME, InteriorStyle, MaterialSet
from cleave.prep.model import ConvexPiece, PreparedMesh, SurfaceMesh
from cleave_geometry.hull import HULL_OK, convex_hull
from cleave_geometry.triangles import corner_volume

FloatArray = NDArray[np.float64]

#: Name of the material of interior (cut or repair-added) faces.
INTERIOR_MATERIAL = INTERIOR_NAME


@dataclass(eq=False)
class Source:
    """A closed surface ready to be cut, with per-triangle attributes resolved.

    Triangles marked ``generated`` (repair fills, earlier cuts) carry the interior
    material; if they had no interior UVs yet they get planar-projected ones.
    ``material_set`` describes the materials (aligned with ``material_names``, the
    interior included), or is ``None``.
    """

    id: str
    surface: SurfaceMesh
    volume: float
    hulls: tuple[ConvexPiece, ...]
    material_names: tuple[str, ...]
    interior_material: int
    materials: NDArray[np.int32]
    corner_uvs: NDArray[np.float32]
    corner_normals: NDArray[np.float32]
    generated: NDArray[np.bool_]
    tri_normals: FloatArray
    exterior_area: float
    material_set: MaterialSet | None = None
    _cache: dict[str, Any] = field(default_factory=dict)

    def with_interior(self, style: InteriorStyle | None) -> Source:
        """This source with its interior (cut-face) material restyled by a request;
        ``None``: itself. The copy shares the cached topology."""
        if style is None:
            return self
        base = (self.material_set or MaterialSet(())).padded(len(self.material_names))
        material = style.apply(base.get(self.interior_material))
        styled = base.with_material(self.interior_material, material)
        return replace(self, material_set=styled, _cache=self._cache)

    def edge_pairs(self) -> NDArray[np.int64] | None:
        """``(E, 4)`` rows ``(t, k, u, j)``: triangle ``t``'s edge ``k`` (from corner ``k``
        to ``k + 1``) is triangle ``u``'s edge ``j`` reversed, for every edge; ``None``
        unless every edge has exactly two triangles using it in opposite directions
        (computed once)."""
        if "edge_pairs" not in self._cache:
            self._cache["edge_pairs"] = _edge_pairs(
                self.triangles_int64(), len(self.surface.positions)
            )
        pairs: NDArray[np.int64] | None = self._cache["edge_pairs"]
        return pairs

    def edge_adjacency(self) -> NDArray[np.int32] | None:
        """``(T, 3)``: the triangle across each triangle's edge ``k`` (from corner ``k`` to
        ``k + 1``), from :meth:`edge_pairs`; ``None`` where that is (computed once)."""
        if "edge_adjacency" not in self._cache:
            pairs = self.edge_pairs()
            adj: NDArray[np.int32] | None = None
            if pairs is not None:
                adj = np.full((len(self.surface.triangles), 3), -1, dtype=np.int32)
                adj[pairs[:, 0], pairs[:, 1]] = pairs[:, 2]
                adj[pairs[:, 2], pairs[:, 3]] = pairs[:, 0]
            self._cache["edge_adjacency"] = adj
        out: NDArray[np.int32] | None = self._cache["edge_adjacency"]
        return out

    def unit_corner_normals(self) -> NDArray[np.float32]:
        """The corner normals scaled to unit length (zero ones kept; computed once)."""
        out: NDArray[np.float32] | None = self._cache.get("unit_normals")
        if out is None:
            nrm = self.corner_normals.astype(np.float64)
            ln = np.sqrt(np.einsum("ijk,ijk->ij", nrm, nrm))[..., None]
            out = np.where(ln > 0, nrm / np.where(ln > 0, ln, 1.0), nrm).astype(np.float32)
            self._cache["unit_normals"] = out
        return out

    def centred_positions(self) -> FloatArray:
        """The vertex positions relative to :attr:`centre`, contiguous (computed once;
        read-only)."""
        out: FloatArray | None = self._cache.get("centred")
        if out is None:
            out = np.ascontiguousarray(self.surface.positions - self.centre)
            out.flags.writeable = False
            self._cache["centred"] = out
        return out

    def triangles_int64(self) -> NDArray[np.int64]:
        """The triangles as a contiguous int64 array, as the kernels take them (made once)."""
        t: NDArray[np.int64] | None = self._cache.get("tris64")
        if t is None:
            t = np.ascontiguousarray(self.surface.triangles, dtype=np.int64)
            self._cache["tris64"] = t
        return t

    def hull_points(self) -> FloatArray:
        """The vertices of the convex hull of the surface (computed once; all vertices
        when the hull cannot be made): what any convex region must hold to hold the
        mesh."""
        out: FloatArray | None = self._cache.get("hull_points")
        if out is None:
            pos = np.ascontiguousarray(self.surface.positions, dtype=np.float64)
            status, used, _ = convex_hull(pos - self.centre, 1e-12 * max(self.size, 1e-300))
            out = pos[used] if status == HULL_OK else pos
            out.flags.writeable = False
            self._cache["hull_points"] = out
        return out

    @property
    def bounds(self) -> FloatArray:
        """(2, 3) min and max corner (computed once; read-only)."""
        b: FloatArray | None = self._cache.get("bounds")
        if b is None:
            p = self.surface.positions
            b = np.asarray(np.stack([p.min(axis=0), p.max(axis=0)]))
            b.flags.writeable = False
            self._cache["bounds"] = b
        return b

    @property
    def centre(self) -> FloatArray:
        """The bounding box's centre, ``0.5 * (lo + hi)``."""
        b = self.bounds
        return np.asarray(0.5 * (b[0] + b[1]))

    @property
    def size(self) -> float:
        """Bounding-box diagonal."""
        b = self.bounds
        return float(np.linalg.norm(b[1] - b[0]))


def _resolve(
    ident: str,
    surface: SurfaceMesh,
    hulls: tuple[ConvexPiece, ...],
    uv_scale: float,
    retag: bool,
) -> Source:
    tris = np.asarray(surface.triangles, dtype=np.int64)
    if tris.ndim != 2 or tris.shape[1] != 3 or len(tris) < 4:
        raise FractureError("the mesh has no closed surface to fracture")
    surface = spatially_ordered(surface)
    pos = np.asarray(surface.positions, dtype=np.float64)
    tris = np.asarray(surface.triangles, dtype=np.int64)
    names = tuple(surface.material_names)
    if INTERIOR_MATERIAL in names:
        interior = names.index(INTERIOR_MATERIAL)
    else:
        interior = len(names)
        names = (*names, INTERIOR_MATERIAL)
    corners = pos[tris]
    cross = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    dbl = np.linalg.norm(cross, axis=1)
    tri_n = cross / np.maximum(dbl, 1e-300)[:, None]
    gen = np.asarray(surface.generated, dtype=bool).copy()
    mats = np.asarray(surface.materials, dtype=np.int32).copy()
    if surface.corner_uvs is None:
        uvs = np.zeros((len(tris), 3, 2), dtype=np.float32)
    else:
        uvs = np.asarray(surface.corner_uvs, dtype=np.float32).copy()
    material_set = None
    if surface.material_set is not None:
        material_set = surface.material_set.padded(len(names))
    redo = gen & (mats != interior)  # repair-added: not yet interior (earlier cuts are)
    if retag and redo.any():
        g = np.flatnonzero(redo)
        mats[g] = interior
        pts = corners[g].reshape(-1, 3)
        nrm = np.repeat(tri_n[g], 3, axis=0)
        uvs[g] = planar_uvs(pts, nrm, uv_scale).reshape(-1, 3, 2).astype(np.float32)
    volume = corner_volume(corners)
    if not volume > 0:
        raise FractureError("the mesh encloses no volume (is it closed and outward-wound?)")
    return Source(
        id=ident,
        surface=surface,
        volume=volume,
        hulls=hulls,
        material_names=names,
        interior_material=interior,
        materials=mats,
        corner_uvs=uvs,
        corner_normals=np.asarray(surface.corner_normals, dtype=np.float32),
        generated=gen,
        tri_normals=tri_n,
        exterior_area=float(0.5 * dbl[~gen].sum()),
        material_set=material_set,
    )


def spatially_ordered(surface: SurfaceMesh) -> SurfaceMesh:
    """The same surface with its triangles in Morton order of their centroids and its
    vertices numbered by first use in that order (unused ones last). A fracture reads
    and writes the triangles of one cell together, so this order keeps its passes in
    cache: about a fifth faster on the bunny than the file's order."""
    pos = np.asarray(surface.positions, dtype=np.float64)
    tris = np.asarray(surface.triangles, dtype=np.int64)
    if tris.size and (tris.min() < 0 or tris.max() >= len(pos)):
        raise FractureError("a triangle refers to a vertex the mesh does not have")
    order = _morton_order(pos[tris].mean(axis=1))
    tri = tris[order]
    flat = tri.reshape(-1)
    used, first = np.unique(flat, return_index=True)
    unused = np.setdiff1d(np.arange(len(pos)), used, assume_unique=True)
    vertices = np.concatenate([flat[np.sort(first)], unused])
    renumber = np.empty(len(pos), dtype=np.int64)
    renumber[vertices] = np.arange(len(vertices))
    return SurfaceMesh(
        positions=pos[vertices],
        triangles=renumber[tri].astype(np.int32),
        corner_uvs=None if surface.corner_uvs is None else surface.corner_uvs[order],
        corner_normals=surface.corner_normals[order],
        materials=surface.materials[order],
        generated=surface.generated[order],
        material_names=surface.material_names,
        material_set=surface.material_set,
    )


def _morton_order(pos: FloatArray, bits: int = 10) -> NDArray[np.int64]:
    """Indices of ``pos`` sorted by the Morton code of their cell in a ``2^bits`` grid
    over the bounding box (ties by index: deterministic)."""
    if len(pos) == 0:
        return np.zeros(0, dtype=np.int64)
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    q = ((pos - lo) / np.maximum(hi - lo, 1e-300) * ((1 << bits) - 1)).astype(np.int64)
    code = np.zeros(len(pos), dtype=np.int64)
    for b in range(bits):
        for axis in range(3):
            code |= ((q[:, axis] >> b) & 1) << (3 * b + axis)
    return np.argsort(code, kind="stable").astype(np.int64)


def _edge_pairs(tris: NDArray[np.int64], n_vertices: int) -> NDArray[np.int64] | None:
    """See :meth:`Source.edge_pairs`."""
    a = tris.reshape(-1)
    b = tris[:, [1, 2, 0]].reshape(-1)
    key = np.minimum(a, b) * n_vertices + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    if len(ks) % 2 or np.any(ks[0::2] != ks[1::2]) or np.any(ks[1:-1:2] == ks[2::2]):
        return None
    first, second = order[0::2], order[1::2]
    if np.any(a[first] != b[second]) or np.any(b[first] != a[second]):
        return None  # two triangles using the edge in the same direction
    return np.column_stack([first // 3, first % 3, second // 3, second % 3]).astype(np.int64)


_PREPARED: weakref.WeakKeyDictionary[PreparedMesh, dict[float, Source]] = (
    weakref.WeakKeyDictionary()
)


def source_from_prepared(prepared: PreparedMesh, uv_scale: float = 1.0) -> Source:
    """The source of a prepared mesh (cached per mesh object, with its manifold)."""
    per = _PREPARED.setdefault(prepared, {})
    src = per.get(uv_scale)
    if src is None:
        src = _resolve(prepared.id, prepared.surface, prepared.hulls, uv_scale, retag=True)
        per[uv_scale] = src
    return src


def source_from_surface(
    ident: str, surface: SurfaceMesh, hulls: tuple[ConvexPiece, ...] = (), uv_scale: float = 1.0
) -> Source:
    """A source from a bare closed surface (e.g. a fragment's mesh for repeated fracture)."""
    return _resolve(ident, surface, hulls, uv_scale, retag=True)
