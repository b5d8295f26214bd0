"""Render attributes of a cut piece: exterior triangles keep (interpolate) the source's
UVs, normals and materials; cut faces get the interior material and planar UVs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cleave.engine._manifold import Piece
from cleave.engine._parallel import run_parts, split_even
from cleave.engine.attributes._attr_kernel import exterior, interior
from cleave.engine.placement.cells import AlignedCells
from cleave.engine.source.surface import Source
from cleave.prep.model import SurfaceMesh

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Assembled:
    """A fragment's render mesh plus, per cut triangle, the cutter face code."""

    mesh: SurfaceMesh
    cut: NDArray[np.bool_]
    code: NDArray[np.int64]


Attributes = tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.int32], NDArray[np.bool_]]


def attributes(
    source: Source,
    cells: AlignedCells,
    pos: FloatArray,
    tri: NDArray[np.integer],
    face_id: NDArray[np.int64],
    from_mesh: NDArray[np.bool_],
    uv_scale: float,
    whole: NDArray[np.bool_] | None = None,
    dest: NDArray[np.int64] | None = None,
) -> Attributes:
    """Corner UVs, corner normals, materials and the generated flag of every triangle
    (exterior: interpolated from its source triangle — copied when ``whole``, the source
    triangle itself; cut: interior, planar UVs); triangle ``r``'s go to row ``dest[r]``
    (default: row ``r``)."""
    n = len(tri)
    if dest is None:
        dest = np.arange(n, dtype=np.int64)
    uvs = np.empty((n, 3, 2), dtype=np.float32)
    nrm = np.empty((n, 3, 3), dtype=np.float32)
    mats = np.empty(n, dtype=np.int32)
    gen = np.empty(n, dtype=bool)
    surf = source.surface
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    tri = np.ascontiguousarray(tri, dtype=np.int64)
    face_id = np.ascontiguousarray(face_id, dtype=np.int64)
    from_mesh = np.ascontiguousarray(from_mesh, dtype=np.bool_)
    dest = np.ascontiguousarray(dest, dtype=np.int64)
    ext = (
        pos,
        tri,
        face_id,
        from_mesh,
        np.zeros(n, dtype=np.bool_) if whole is None else whole,
        np.ascontiguousarray(surf.positions, dtype=np.float64),
        source.triangles_int64(),
        source.corner_uvs,
        source.corner_normals,
        source.unit_corner_normals(),
        source.materials,
        source.generated,
        uvs,
        nrm,
        mats,
        gen,
        dest,
    )
    cut = (
        pos,
        tri,
        face_id,
        from_mesh,
        np.ascontiguousarray(cells.face_normals, dtype=np.float64),
        np.ascontiguousarray(cells.region_normals, dtype=np.float64),
        float(uv_scale),
        int(source.interior_material),
        uvs,
        nrm,
        mats,
        gen,
        dest,
    )

    def part(r0: int, r1: int) -> None:
        exterior(*ext, r0, r1)
        interior(*cut, r0, r1)

    run_parts(part, split_even(n))
    return uvs, nrm, mats, gen


def assemble(
    source: Source,
    cells: AlignedCells,
    piece: Piece,
    uv_scale: float,
    attrs: Attributes | None = None,
) -> Assembled:
    """The render mesh of ``piece`` (``attrs``: precomputed :func:`attributes`)."""
    if attrs is None:
        attrs = attributes(
            source,
            cells,
            piece.positions,
            piece.triangles,
            piece.face_id,
            piece.from_mesh,
            uv_scale,
        )
    uvs, nrm, mats, gen = attrs
    mesh = SurfaceMesh(
        positions=piece.positions,
        triangles=np.asarray(piece.triangles, dtype=np.int32),
        corner_uvs=uvs,
        corner_normals=nrm,
        materials=mats,
        generated=gen,
        material_names=source.material_names,
        material_set=source.material_set,
    )
    code = np.where(piece.from_mesh, -1, piece.face_id)
    return Assembled(mesh=mesh, cut=~piece.from_mesh, code=code)
