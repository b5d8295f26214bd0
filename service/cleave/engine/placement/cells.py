"""A pattern's cells placed in the mesh frame by an alignment."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cleave.engine.placement.align import Alignment
from cleave_patterns import Pattern

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class AlignedCells:
    """Cells in mesh coordinates (flat arrays, same layout as ``VoronoiCells``).

    ``region_normals``/``region_offsets`` and ``region_vertices``/``region_faces`` describe
    the aligned pattern region; ``lo``/``hi`` are per-cell bounding boxes.
    """

    count: int
    sites: FloatArray
    vertices: FloatArray
    cell_vertex_offsets: NDArray[np.int64]
    cell_face_offsets: NDArray[np.int64]
    face_vertex_offsets: NDArray[np.int64]
    face_vertices: NDArray[np.int32]
    face_neighbors: NDArray[np.int32]
    face_normals: FloatArray
    face_offsets: FloatArray
    lo: FloatArray
    hi: FloatArray
    region_normals: FloatArray
    region_offsets: FloatArray
    region_vertices: FloatArray
    region_faces: tuple[NDArray[np.int64], ...]
    #: The pattern's own (unaligned) cells: what every alignment of it shares (the
    #: topology caches of the cutting kernels are kept per pattern).
    pattern_cells: object = None

    def cell_vertices(self, i: int) -> FloatArray:
        """Vertices of cell ``i``."""
        return self.vertices[self.cell_vertex_offsets[i] : self.cell_vertex_offsets[i + 1]]

    def cell_faces(self, i: int) -> list[NDArray[np.int32]]:
        """Faces of cell ``i`` (local vertex indices, CCW from outside)."""
        fo = self.face_vertex_offsets
        return [
            self.face_vertices[fo[f] : fo[f + 1]]
            for f in range(int(self.cell_face_offsets[i]), int(self.cell_face_offsets[i + 1]))
        ]


def align_cells(pattern: Pattern, alignment: Alignment) -> AlignedCells:
    """The cells of ``pattern`` under ``alignment`` (a similarity: planes map exactly)."""
    c = pattern.cells
    verts = alignment.to_mesh(c.vertices)
    normals = alignment.normals_to_mesh(c.face_normals)
    offsets = alignment.scale * c.face_offsets + normals @ alignment.origin
    n = c.count
    starts = np.asarray(c.cell_vertex_offsets[:-1], dtype=np.int64)
    if n and np.all(np.diff(c.cell_vertex_offsets) > 0):  # each cell's vertices contiguous
        lo = np.minimum.reduceat(verts, starts, axis=0)
        hi = np.maximum.reduceat(verts, starts, axis=0)
    else:
        owner = np.repeat(np.arange(n), np.diff(c.cell_vertex_offsets))
        lo = np.full((n, 3), np.inf)
        hi = np.full((n, 3), -np.inf)
        np.minimum.at(lo, owner, verts)
        np.maximum.at(hi, owner, verts)
    poly = pattern.spec.region.polytope
    rn = alignment.normals_to_mesh(poly.normals)
    return AlignedCells(
        count=n,
        sites=alignment.to_mesh(c.sites),
        vertices=verts,
        cell_vertex_offsets=c.cell_vertex_offsets,
        cell_face_offsets=c.cell_face_offsets,
        face_vertex_offsets=c.face_vertex_offsets,
        face_vertices=c.face_vertices,
        face_neighbors=c.face_neighbors,
        face_normals=normals,
        face_offsets=offsets,
        lo=lo,
        hi=hi,
        region_normals=rn,
        region_offsets=alignment.scale * poly.offsets + rn @ alignment.origin,
        region_vertices=alignment.to_mesh(poly.vertices),
        region_faces=tuple(poly.faces),
        pattern_cells=c,
    )
