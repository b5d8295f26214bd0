"""A minimal, byte-deterministic glTF 2.0 binary (GLB) writer: one node per fragment,
one primitive per material, a summary in node ``extras`` and each node's rigid body as
standard glTF physics (:mod:`cleave.engine.output.gltf_physics`)."""

from __future__ import annotations

import json
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import orjson
from numpy.typing import NDArray

from cleave.engine._parallel import run_parts, split_weighted
from cleave.engine.output._dedupe_kernel import render_vertices
from cleave.engine.output.gltf_materials import add_materials, flip_v, normal_mapped, tangents
from cleave.engine.output.gltf_physics import BodyPhysics, PhysicsWriter
from cleave.prep.materials import MaterialSet
from cleave.prep.model import SurfaceMesh

_ARRAY_BUFFER = 34962
_ELEMENT_ARRAY_BUFFER = 34963
_FLOAT = 5126
_UINT = 5125


@dataclass(frozen=True, eq=False)
class GlbNode:
    """One node: a name, its translation, a render mesh (positions relative to the
    translation), JSON ``extras`` and optionally its rigid body (mesh coordinates)."""

    name: str
    translation: NDArray[np.float64]
    mesh: SurfaceMesh
    extras: dict[str, Any]
    physics: BodyPhysics | None = None


def render_arrays(
    mesh: SurfaceMesh, origin: NDArray[np.float64]
) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.float32], NDArray[np.uint32]]:
    """Indexed render vertices (corners with equal position and attributes shared):
    positions relative to ``origin``, unit normals, UVs, and triangle indices grouped
    by material (ascending)."""
    blob, count, _, _ = _render(mesh, origin, len(mesh.material_names))
    f = blob[: 32 * count].view(np.float32)
    return (
        f[: 3 * count].reshape(-1, 3),
        f[3 * count : 6 * count].reshape(-1, 3),
        f[6 * count :].reshape(-1, 2),
        blob[32 * count :].view(np.uint32).reshape(-1, 3),
    )


def _render(
    mesh: SurfaceMesh, origin: NDArray[np.float64], n_mats: int
) -> tuple[NDArray[np.uint8], int, list[int], NDArray[np.float64]]:
    """:func:`_dedupe_kernel.render_vertices` of ``mesh`` (materials below ``n_mats``)."""
    n = mesh.triangle_count
    if mesh.corner_uvs is None:
        uv = np.zeros((n, 3, 2), dtype=np.float32)
    else:
        uv = np.ascontiguousarray(mesh.corner_uvs, dtype=np.float32).reshape(n, 3, 2)
    blob, count, sizes, bounds = render_vertices(
        np.ascontiguousarray(mesh.positions, dtype=np.float64),
        np.ascontiguousarray(mesh.triangles, dtype=np.int32),
        np.ascontiguousarray(mesh.corner_normals, dtype=np.float32).reshape(n, 3, 3),
        uv,
        np.ascontiguousarray(mesh.materials, dtype=np.int32),
        n_mats,
        np.ascontiguousarray(origin, dtype=np.float64),
    )
    if count < 0:
        raise ValueError(f"a triangle's material is not one of the {n_mats} materials")
    return blob, int(count), sizes.tolist(), bounds


def _render_all(
    nodes: Sequence[GlbNode], n_mats: int
) -> list[tuple[NDArray[np.uint8], int, list[int], NDArray[np.float64]]]:
    """:func:`_render` of every node, the nodes split over the engine's threads."""

    def part(lo: int, hi: int) -> list[Any]:
        return [_render(nodes[i].mesh, nodes[i].translation, n_mats) for i in range(lo, hi)]

    sizes = np.array([node.mesh.triangle_count for node in nodes], dtype=np.int64)
    return [r for rendered in run_parts(part, split_weighted(sizes)) for r in rendered]


class _Builder:
    """The binary chunk (a list of blocks, joined once) with its views and accessors."""

    def __init__(self) -> None:
        self.chunks: list[NDArray[np.uint8]] = []
        self.size = 0
        self.views: list[dict[str, Any]] = []
        self.accessors: list[dict[str, Any]] = []

    def block(self, data: NDArray[np.uint8]) -> int:
        """Append ``data`` (a multiple of 4 bytes) to the chunk; its byte offset."""
        at = self.size
        self.chunks.append(data)
        self.size += data.nbytes
        return at

    def accessor(
        self,
        offset: int,
        count: int,
        kind: str,
        ctype: int,
        target: int,
        bounds: NDArray[np.float64] | None = None,
    ) -> int:
        """One accessor (and its view) over ``count`` elements of 4-byte components at
        byte ``offset`` of the chunk."""
        length = 4 * count * _WIDTH[kind]
        self.views.append(
            {"buffer": 0, "byteOffset": offset, "byteLength": length, "target": target}
        )
        acc: dict[str, Any] = {
            "bufferView": len(self.views) - 1,
            "componentType": ctype,
            "count": count,
            "type": kind,
        }
        if bounds is not None:
            acc["min"], acc["max"] = bounds.tolist()
        self.accessors.append(acc)
        return len(self.accessors) - 1


_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}


def _json(doc: dict[str, Any]) -> bytes:
    """Compact JSON with sorted keys. NaN and infinity are refused: orjson writes them as
    ``null``, so a document with a ``null`` is checked again by the standard encoder."""
    js = orjson.dumps(doc, option=orjson.OPT_SORT_KEYS)
    if b"null" in js:
        json.dumps(doc, allow_nan=False)  # ValueError on a non-finite number
    return js


def write_glb(
    nodes: Sequence[GlbNode],
    material_names: Sequence[str],
    interior: int,
    extras: dict[str, Any],
    material_set: MaterialSet | None = None,
) -> bytes:
    """The GLB of ``nodes``; materials as ``material_set`` describes them (textures
    embedded: :mod:`cleave.engine.output.gltf_materials`), else flat, ``interior`` as a cut
    surface."""
    b = _Builder()
    physics = PhysicsWriter(b)
    gl_nodes: list[dict[str, Any]] = []
    gl_meshes: list[dict[str, Any]] = []
    n_mats = len(material_names)
    for node, rendered in zip(nodes, _render_all(nodes, n_mats), strict=True):
        blob, count, sizes, bounds = rendered
        mapped = normal_mapped(material_set, sizes)
        tangent = tangents(blob, count) if any(mapped) else None
        flip_v(blob, count)
        at = b.block(blob)
        a_pos = b.accessor(at, count, "VEC3", _FLOAT, _ARRAY_BUFFER, bounds if count else None)
        a_nrm = b.accessor(at + 12 * count, count, "VEC3", _FLOAT, _ARRAY_BUFFER)
        a_uv = b.accessor(at + 24 * count, count, "VEC2", _FLOAT, _ARRAY_BUFFER)
        attributes = {"POSITION": a_pos, "NORMAL": a_nrm, "TEXCOORD_0": a_uv}
        with_tangents = attributes
        if tangent is not None:
            a_tan = b.accessor(b.block(tangent), count, "VEC4", _FLOAT, _ARRAY_BUFFER)
            with_tangents = {**attributes, "TANGENT": a_tan}
        prims = []
        at += 32 * count
        for m, size in enumerate(sizes):
            if not size:
                continue
            a_idx = b.accessor(at, 3 * size, "SCALAR", _UINT, _ELEMENT_ARRAY_BUFFER)
            at += 12 * size
            attrs = with_tangents if mapped[m] else attributes
            prims.append({"attributes": attrs, "indices": a_idx, "material": m, "mode": 4})
        gl_meshes.append({"name": node.name, "primitives": prims})
        gl_nodes.append(
            {
                "name": node.name,
                "mesh": len(gl_meshes) - 1,
                "translation": [float(x) for x in node.translation],
                "extras": node.extras,
            }
        )
        physics.add(gl_nodes[-1], node.physics, node.translation)
    doc: dict[str, Any] = {
        "asset": {"version": "2.0", "generator": "cleave"},
        "scene": 0,
        "scenes": [{"name": "fracture", "nodes": list(range(len(gl_nodes))), "extras": extras}],
        "nodes": gl_nodes,
        "meshes": gl_meshes,
        "accessors": b.accessors,
        "bufferViews": b.views,
    }
    add_materials(doc, b, material_names, interior, material_set)
    physics.finish(doc)
    if b.size:
        doc["buffers"] = [{"byteLength": b.size}]
    for key in ("accessors", "bufferViews"):
        if not doc[key]:
            doc.pop(key)
    js = _json(doc)
    js += b" " * (-len(js) % 4)
    total = 12 + 8 + len(js) + (8 + b.size if b.size else 0)
    parts: list[bytes | memoryview] = [
        struct.pack("<III", 0x46546C67, 2, total),
        struct.pack("<II", len(js), 0x4E4F534A),
        js,
    ]
    if b.size:
        parts += [struct.pack("<II", b.size, 0x004E4942), *(c.data for c in b.chunks)]
    return b"".join(parts)
