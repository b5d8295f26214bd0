"""Render attributes of a cut piece: exterior triangles keep (interpolate) the source's
UVs, normals and materials; cut faces get the interior material and planar UVs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cleave.engine._attr_kernel import exterior
from cleave.engine._manifold import Piece
from cleave.engine.cells import AlignedCells
from cleave.engine.source import Source
from cleave.engine.uv import planar_uvs
from cleave.prep.model import SurfaceMesh

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Assembled:
    """A fragment's render mesh plus, per cut triangle, the cutter face code."""

    mesh: SurfaceMesh
    cut: NDArray[np.bool_]
    code: NDArray[np.int64]


def cutter_normals(cells: AlignedCells, codes: NDArray[np.int64]) -> FloatArray:
    """The plane normal of each cutter face code (cell face row or ``F + region plane``)."""
    n_faces = len(cells.face_normals)
    out = np.empty((len(codes), 3))
    is_cell = codes < n_faces
    out[is_cell] = cells.face_normals[codes[is_cell]]
    out[~is_cell] = cells.region_normals[codes[~is_cell] - n_faces]
    return out


def barycentric(points: FloatArray, tri: FloatArray) -> FloatArray:
    """Barycentric coordinates (n, 3) of ``points`` (n, 3) in triangles ``tri`` (n, 3, 3)."""
    a = tri[:, 0]
    v0 = tri[:, 1] - a
    v1 = tri[:, 2] - a
    v2 = points - a
    d00 = np.einsum("ij,ij->i", v0, v0)
    d01 = np.einsum("ij,ij->i", v0, v1)
    d11 = np.einsum("ij,ij->i", v1, v1)
    d20 = np.einsum("ij,ij->i", v2, v0)
    d21 = np.einsum("ij,ij->i", v2, v1)
    den = d00 * d11 - d01 * d01
    den = np.where(den == 0, 1.0, den)
    v = (d11 * d20 - d01 * d21) / den
    w = (d00 * d21 - d01 * d20) / den
    return np.column_stack([1.0 - v - w, v, w])


Attributes = tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.int32], NDArray[np.bool_]]


def attributes(
    source: Source,
    cells: AlignedCells,
    pos: FloatArray,
    tri: NDArray[np.int64],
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
    if from_mesh.any():
        surf = source.surface
        exterior(
            np.ascontiguousarray(pos, dtype=np.float64),
            np.ascontiguousarray(tri, dtype=np.int64),
            np.ascontiguousarray(face_id, dtype=np.int64),
            np.ascontiguousarray(from_mesh, dtype=np.bool_),
            np.zeros(n, dtype=np.bool_) if whole is None else whole,
            np.ascontiguousarray(surf.positions, dtype=np.float64),
            source._cache_tris(),
            source.corner_uvs,
            source.corner_normals,
            source.unit_corner_normals(),
            source.materials,
            source.generated,
            uvs,
            nrm,
            mats,
            gen,
            np.ascontiguousarray(dest, dtype=np.int64),
        )
    cut = ~from_mesh
    if cut.any():
        plane_n = cutter_normals(cells, face_id[cut])
        c = pos[tri[cut]]  # (m, 3, 3) corners of the cut triangles
        geo = np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
        sign = np.where(np.einsum("ij,ij->i", geo, plane_n) < 0, -1.0, 1.0)
        flat = plane_n * sign[:, None]
        rows = dest[cut]
        nrm[rows] = np.repeat(flat[:, None, :], 3, axis=1)
        uvs[rows] = planar_uvs(c.reshape(-1, 3), np.repeat(plane_n, 3, axis=0), uv_scale).reshape(
            -1, 3, 2
        )
        mats[rows] = source.interior_material
        gen[rows] = True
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
        triangles=piece.triangles.astype(np.int32),
        corner_uvs=uvs,
        corner_normals=nrm,
        materials=mats,
        generated=gen,
        material_names=source.material_names,
    )
    code = np.where(piece.from_mesh, -1, piece.face_id)
    return Assembled(mesh=mesh, cut=~piece.from_mesh, code=code)
