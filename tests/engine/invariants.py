"""Checks of a fracture result against its source (shared by the engine tests)."""

from __future__ import annotations

import manifold3d as m3
import numpy as np

from cleave.engine import FractureResult, as_source
from cleave.engine.fracture import FractureStream
from cleave.engine.placement.cells import AlignedCells
from cleave.prep.model import PreparedMesh


def check_closed(result: FractureResult) -> None:
    """Every fragment is a closed 2-manifold that manifold3d accepts, in one connected
    piece (unless a tiny island was merged into it)."""
    for f in result.fragments:
        mesh = m3.Mesh64(
            np.array(f.mesh.positions, dtype=np.float64, order="C"),
            np.array(f.mesh.triangles, dtype=np.uint64, order="C"),
        )
        man = m3.Manifold(mesh)
        assert man.status() == m3.Error.NoError, f.id
        if not f.merged_cells:  # a merged tiny island may touch its host along a face
            assert len(man.decompose()) == 1, f"{f.id} is not one connected piece"


def check_volume_and_area(result: FractureResult, pm: PreparedMesh) -> None:
    """Volumes sum to the mesh volume and the exterior area is preserved (1e-6 rel)."""
    src = as_source(pm)
    total = sum(f.volume for f in result.fragments)
    assert abs(total - src.volume) <= 1e-6 * src.volume
    ext = sum(f.exterior_area for f in result.fragments)
    assert abs(ext - src.exterior_area) <= 1e-6 * src.exterior_area
    assert all(f.volume > 0 for f in result.fragments)


def check_in_cells(stream: FractureStream, result: FractureResult) -> None:
    """Each broken fragment lies in its cell; remainder fragments lie in no broken cell
    (so, with the volume sum, fragments do not overlap)."""
    cells: AlignedCells = stream.cells
    tol = 1e-9 * stream.source.size
    fo = cells.cell_face_offsets
    broken = set(np.flatnonzero(stream.broken).tolist())
    for f in result.fragments:
        # triangle centroids: each lies in one of the fragment's cells (a tiny merged
        # island brings its own cell), or for remainder material in no broken cell
        cent = f.mesh.positions[f.mesh.triangles].mean(axis=1)
        own = {f.cell, *f.merged_cells}
        ok = np.zeros(len(cent), dtype=bool)
        for c in own - {-1}:
            n = cells.face_normals[fo[c] : fo[c + 1]]
            d = cells.face_offsets[fo[c] : fo[c + 1]]
            ok |= np.all(cent @ n.T <= d + tol, axis=1)
        if -1 in own:
            strictly_broken = np.zeros(len(cent), dtype=bool)
            for c in broken:
                n = cells.face_normals[fo[c] : fo[c + 1]]
                d = cells.face_offsets[fo[c] : fo[c + 1]]
                strictly_broken |= np.all(cent @ n.T < d - tol, axis=1)
            ok |= ~strictly_broken
        assert ok.all(), f"fragment {f.id} reaches outside its cells {sorted(own)}"


def check_interior_faces(stream: FractureStream, result: FractureResult) -> None:
    """Cut faces carry the interior material and lie on a plane of a cell."""
    cells = stream.cells
    tol = 1e-7 * stream.source.size
    for f in result.fragments:
        cut = np.asarray(f.mesh.generated) & (np.asarray(f.mesh.materials) == f.interior_material)
        assert np.all(f.mesh.materials[np.asarray(f.mesh.generated)] == f.interior_material)
        if not cut.any():
            continue
        cent = f.mesh.positions[f.mesh.triangles[cut]].mean(axis=1)
        planes = np.vstack(
            [
                np.column_stack([cells.face_normals, cells.face_offsets]),
                np.column_stack([cells.region_normals, cells.region_offsets]),
            ]
        )
        dist = np.abs(cent @ planes[:, :3].T - planes[:, 3])
        src_gen = stream.source.generated.any()
        on_plane = dist.min(axis=1) <= tol
        if not src_gen:
            assert on_plane.all(), f"{f.id}: a cut face off every cell plane"
