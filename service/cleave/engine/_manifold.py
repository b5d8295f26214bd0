"""The engine's only contact with manifold3d: conversions and boolean operations."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import manifold3d as m3
import numpy as np
from numpy.typing import NDArray

from cleave.errors import FractureError
from cleave_geometry.triangles import corner_volume

FloatArray = NDArray[np.float64]
#: manifold3d ships no type stubs: its objects are typed as Any here.
Manifold = Any


def _buf(a: NDArray[Any], dtype: Any = None) -> NDArray[Any]:
    """A writable C-contiguous copy (manifold3d refuses read-only arrays)."""
    return np.array(a, dtype=dtype, order="C", copy=True)


@dataclass(frozen=True, eq=False)
class Piece:
    """A closed triangle mesh out of manifold3d: ``face_id`` per triangle, and whether the
    triangle comes from the cut mesh (``from_mesh``) or from a cutter."""

    positions: FloatArray
    triangles: NDArray[np.integer]
    face_id: NDArray[np.int64]
    from_mesh: NDArray[np.bool_]
    known_volume: float | None = None

    @property
    def volume(self) -> float:
        """Enclosed volume (computed once)."""
        if self.known_volume is not None:
            return self.known_volume
        vol = corner_volume(self.positions[self.triangles])
        object.__setattr__(self, "known_volume", vol)
        return vol


def mesh_manifold(positions: FloatArray, triangles: NDArray[np.integer], what: str) -> Manifold:
    """A manifold of a closed mesh; ``face_id`` = triangle index. Raises if not manifold."""
    tri = _buf(triangles, dtype=np.uint64)
    mesh = m3.Mesh64(
        _buf(positions, dtype=np.float64),
        tri,
        face_id=np.arange(len(tri), dtype=np.uint64),
    )
    man: Manifold = m3.Manifold(mesh)
    if man.status() != m3.Error.NoError:
        raise FractureError(f"{what} is not a closed 2-manifold ({man.status().name})")
    return man


def convex_manifold(
    vertices: FloatArray,
    faces: Sequence[NDArray[np.integer]],
    face_ids: NDArray[np.int64],
    id_offset: int,
) -> Manifold:
    """A convex polytope from its CCW polygon faces; each face's triangles carry its ID
    plus ``id_offset``."""
    tris = []
    ids = []
    for f, fid in zip(faces, face_ids, strict=True):
        f = np.asarray(f, dtype=np.int64)
        k = len(f) - 2
        tris.append(np.column_stack([np.full(k, f[0]), f[1:-1], f[2:]]))
        ids.append(np.full(k, fid + id_offset, dtype=np.int64))
    tri = _buf(np.concatenate(tris), dtype=np.uint64)
    mesh = m3.Mesh64(
        _buf(vertices, dtype=np.float64),
        tri,
        face_id=_buf(np.concatenate(ids), dtype=np.uint64),
    )
    out: Manifold = m3.Manifold(mesh)
    return out


def pieces(man: Manifold, mesh_triangles: int, split: bool = True) -> list[Piece]:
    """The connected components of ``man`` (or ``man`` whole) as arrays."""
    parts = man.decompose() if split else [man]
    out = []
    for part in parts:
        if part.is_empty():
            continue
        out.append(to_piece(part, mesh_triangles))
    return out


def to_piece(man: Manifold, mesh_triangles: int) -> Piece:
    """Arrays of one manifold. Face IDs below ``mesh_triangles`` are triangles of the cut
    mesh; cutter face IDs are offset by ``mesh_triangles`` (removed here)."""
    mesh = man.to_mesh64()
    pos = np.array(np.asarray(mesh.vert_properties)[:, :3], dtype=np.float64, order="C")
    tri = np.array(mesh.tri_verts, dtype=np.int64).reshape(-1, 3)
    fid = np.array(mesh.face_id, dtype=np.int64)
    from_mesh = fid < mesh_triangles
    fid = np.where(from_mesh, fid, fid - mesh_triangles)
    return Piece(pos, tri, fid, from_mesh)


def intersect(a: Manifold, b: Manifold) -> Manifold:
    """``a ∩ b``."""
    out: Manifold = a ^ b
    return out


def hull_points(points: FloatArray) -> Manifold:
    """The convex hull of ``points``."""
    out: Manifold = m3.Manifold.hull_points(_buf(points, np.float64))
    return out


def subtract(a: Manifold, others: Sequence[Manifold]) -> Manifold:
    """``a`` minus the union of ``others``."""
    if not others:
        return a
    out: Manifold = m3.Manifold.batch_boolean([a, *others], m3.OpType.Subtract)
    return out


def union(parts: Sequence[Manifold]) -> Manifold:
    """The union of ``parts``."""
    out: Manifold = m3.Manifold.batch_boolean(list(parts), m3.OpType.Add)
    return out


def volume(man: Manifold) -> float:
    """Volume (forces evaluation)."""
    return float(man.volume())
