"""Reference cutting path: manifold3d booleans, one per cell that reaches the mesh.

Exact and robust; its cost grows with cells × triangles. The fast kernel falls back to it.
Face IDs of cutter triangles: cell face row ``f`` (``0 <= f < F``), or ``F + k`` for plane
``k`` of the aligned region.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cleave.engine import _manifold as mf
from cleave.engine.cut.cavities import attach_cavities
from cleave.engine.islands.merge import RawIsland
from cleave.engine.placement.cells import AlignedCells
from cleave.engine.source.surface import Source


def source_manifold(source: Source) -> mf.Manifold:
    """The source's manifold (built once per source)."""
    man = source._cache.get("manifold")
    if man is None:
        man = mf.mesh_manifold(source.surface.positions, source.surface.triangles, "the mesh")
        source._cache["manifold"] = man
    return man


def cell_manifold(cells: AlignedCells, c: int, offset: int) -> mf.Manifold:
    """Cell ``c`` as a manifold whose face IDs are its face rows (+ ``offset``)."""
    f0, f1 = int(cells.cell_face_offsets[c]), int(cells.cell_face_offsets[c + 1])
    return mf.convex_manifold(
        cells.cell_vertices(c), cells.cell_faces(c), np.arange(f0, f1, dtype=np.int64), offset
    )


def region_manifold(cells: AlignedCells, offset: int) -> mf.Manifold:
    """The aligned region; face IDs ``F + k`` (+ ``offset``)."""
    n_faces = len(cells.face_neighbors)
    ids = n_faces + np.arange(len(cells.region_faces), dtype=np.int64)
    return mf.convex_manifold(cells.region_vertices, cells.region_faces, ids, offset)


def touching_cells(
    source: Source, cells: AlignedCells, broken: NDArray[np.bool_]
) -> NDArray[np.int64]:
    """Broken cells whose bounding box meets the mesh's."""
    lo, hi = source.bounds
    hit = np.all(cells.hi >= lo, axis=1) & np.all(cells.lo <= hi, axis=1)
    return np.flatnonzero(hit & broken)


def mesh_inside_region(source: Source, cells: AlignedCells) -> bool:
    """Whether every mesh vertex lies inside the aligned region (then nothing remains)."""
    p = source.surface.positions
    return bool(np.all(p @ cells.region_normals.T <= cells.region_offsets))


def cut(
    source: Source, cells: AlignedCells, broken: NDArray[np.bool_], local: bool
) -> list[RawIsland]:
    """Every island of ``mesh ∩ cell`` for the broken cells, and of the remainder."""
    man = source_manifold(source)
    n_tri = source.surface.triangle_count
    out: list[RawIsland] = []
    hulls = []
    for c in touching_cells(source, cells, broken):
        hull = cell_manifold(cells, int(c), n_tri)
        hulls.append(hull)
        for piece in mf.pieces(mf.intersect(man, hull), n_tri):
            out.append(RawIsland(int(c), piece))
    if local:
        rest = mf.subtract(man, hulls)
    elif mesh_inside_region(source, cells):
        return attach_cavities(out, 1e-9 * abs(source.volume))
    else:
        rest = mf.subtract(man, [region_manifold(cells, n_tri)])
    for piece in mf.pieces(rest, n_tri):
        out.append(RawIsland(-1, piece))
    return attach_cavities(out, 1e-9 * abs(source.volume))
