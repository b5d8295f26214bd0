"""Unite overlapping closed parts with manifold3d (keeping cavities), carrying triangle
attributes across."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from cleave.errors import MeshError
from cleave.prep.nesting import Nesting, flat

Attributes = tuple[
    NDArray[np.float32] | None, NDArray[np.float32], NDArray[np.int32], NDArray[np.bool_]
]


def to_manifold(positions: NDArray[np.float64], triangles: NDArray[np.integer]) -> object:
    """A manifold3d ``Manifold`` of a closed mesh (float64); check ``status()`` yourself."""
    import manifold3d

    mesh = manifold3d.Mesh64(
        vert_properties=np.array(positions, dtype=np.float64, order="C"),  # writeable copy
        tri_verts=np.array(triangles, dtype=np.uint64, order="C"),
    )
    return manifold3d.Manifold(mesh)


def manifold_status(positions: NDArray[np.float64], triangles: NDArray[np.integer]) -> str:
    """The name of manifold3d's status for this mesh (``"NoError"`` when it is accepted)."""
    m = to_manifold(positions, triangles)
    return str(m.status().name)  # type: ignore[attr-defined]


def unite_overlapping(
    positions: NDArray[np.float64],
    triangles: NDArray[np.int64],
    vertex_offsets: NDArray[np.int64],
    attrs: Attributes,
    nest: Nesting | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.int64], Attributes] | None:
    """Union of the closed parts (vertex ranges ``vertex_offsets``), or ``None`` if they
    do not overlap.

    ``nest`` says which parts bound cavities (they face inward): each such part is
    subtracted from the nearest outward part around it, and the union is taken of the
    outward parts so hollowed (a cavity with no part around it is subtracted from the
    whole). Each output triangle descends from one input triangle (manifold3d
    ``face_id``); its corner UVs and normals are interpolated barycentrically in that
    input triangle, its material and ``generated`` flag are copied.
    """
    import manifold3d

    count = len(vertex_offsets) - 1
    nest = flat(count) if nest is None else nest
    outward = nest.outward
    parts = _parts(positions, triangles, vertex_offsets, outward)
    total = sum(p.volume() if out else -p.volume() for p, out in zip(parts, outward, strict=True))
    anchor = _anchors(nest)
    bodies, loose = [], []
    for k in np.flatnonzero(outward).tolist():
        holes = [parts[j] for j in np.flatnonzero(anchor == k).tolist()]
        bodies.append(_subtract(parts[k], holes) if holes else parts[k])
    loose = [parts[j] for j in np.flatnonzero(~outward & (anchor < 0)).tolist()]
    united = _subtract(manifold3d.Manifold.batch_boolean(bodies, manifold3d.OpType.Add), loose)
    if abs(united.volume() - total) <= 1e-12 * max(abs(total), 1e-300):
        return None
    out = united.to_mesh64()
    new_pos = np.asarray(out.vert_properties, dtype=np.float64)[:, :3].copy()
    new_tri = np.asarray(out.tri_verts, dtype=np.int64)
    origin = np.asarray(out.face_id, dtype=np.int64)
    return new_pos, new_tri, _carry(positions, triangles, attrs, new_pos, new_tri, origin)


def _parts(
    positions: NDArray[np.float64],
    triangles: NDArray[np.int64],
    vertex_offsets: NDArray[np.int64],
    outward: NDArray[np.bool_],
) -> list[Any]:
    """Each part as an outward manifold (cavity parts reversed); ``face_id`` is the row
    of each triangle in ``triangles``."""
    import manifold3d

    owner = np.searchsorted(vertex_offsets, triangles[:, 0], side="right") - 1
    parts = []
    for k in range(len(vertex_offsets) - 1):
        rows = np.flatnonzero(owner == k)
        lo, hi = int(vertex_offsets[k]), int(vertex_offsets[k + 1])
        local = triangles[rows] - lo
        mesh = manifold3d.Mesh64(
            vert_properties=np.ascontiguousarray(positions[lo:hi], dtype=np.float64),
            tri_verts=np.ascontiguousarray(local if outward[k] else local[:, ::-1], np.uint64),
            face_id=np.ascontiguousarray(rows, dtype=np.uint64),
        )
        part = manifold3d.Manifold(mesh)
        status = part.status().name
        if status != "NoError":
            raise MeshError(f"a part of the mesh is not a valid closed manifold ({status})")
        parts.append(part)
    return parts


def _anchors(nest: Nesting) -> NDArray[np.int64]:
    """For each cavity part, the nearest outward part around it (``-1``: none); ``-1``
    for the outward parts."""
    outward = nest.outward
    anchor = np.full(len(outward), -1, np.int64)
    for j in np.flatnonzero(~outward).tolist():
        k = int(nest.parent[j])
        while k >= 0 and not outward[k]:
            k = int(nest.parent[k])
        anchor[j] = k
    return anchor


def _subtract(body: Any, holes: list[Any]) -> Any:
    """``body`` minus the union of ``holes``."""
    import manifold3d

    if not holes:
        return body
    return manifold3d.Manifold.batch_boolean([body, *holes], manifold3d.OpType.Subtract)


def _carry(
    positions: NDArray[np.float64],
    triangles: NDArray[np.int64],
    attrs: Attributes,
    new_pos: NDArray[np.float64],
    new_tri: NDArray[np.int64],
    origin: NDArray[np.int64],
) -> Attributes:
    uvs, normals, materials, generated = attrs
    src = positions[triangles[origin]]  # (N, 3, 3)
    corners = new_pos[new_tri]  # (N, 3, 3)
    bary = _barycentric(src, corners)  # (N, 3 corners, 3 weights)
    new_normals = np.einsum("nkw,nwc->nkc", bary, normals[origin].astype(np.float64))
    length = np.linalg.norm(new_normals, axis=2, keepdims=True)
    new_normals = np.where(length > 0, new_normals / np.where(length > 0, length, 1), 0.0)
    new_uvs = None
    if uvs is not None:
        new_uvs = np.einsum("nkw,nwc->nkc", bary, uvs[origin].astype(np.float64)).astype(np.float32)
    return new_uvs, new_normals.astype(np.float32), materials[origin], generated[origin]


def _barycentric(tri: NDArray[np.float64], points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Barycentric weights of ``points`` (N, K, 3) in triangles ``tri`` (N, 3, 3)."""
    a = tri[:, 0][:, None, :]
    e1 = (tri[:, 1] - tri[:, 0])[:, None, :]
    e2 = (tri[:, 2] - tri[:, 0])[:, None, :]
    d = points - a
    d11 = np.sum(e1 * e1, axis=2)
    d12 = np.sum(e1 * e2, axis=2)
    d22 = np.sum(e2 * e2, axis=2)
    p1 = np.sum(d * e1, axis=2)
    p2 = np.sum(d * e2, axis=2)
    det = d11 * d22 - d12 * d12
    safe = np.where(np.abs(det) > 0, det, 1.0)
    v = np.where(np.abs(det) > 0, (d22 * p1 - d12 * p2) / safe, 1 / 3)
    w = np.where(np.abs(det) > 0, (d11 * p2 - d12 * p1) / safe, 1 / 3)
    return np.asarray(np.clip(np.stack([1 - v - w, v, w], axis=2), -0.5, 1.5), np.float64)
