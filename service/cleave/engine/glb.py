"""A minimal, byte-deterministic glTF 2.0 binary (GLB) writer: one node per fragment,
one primitive per material, physics data in node ``extras``."""

from __future__ import annotations

import json
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import orjson
from numpy.typing import NDArray

from cleave.engine._dedupe_kernel import render_vertices
from cleave.prep.model import SurfaceMesh

_ARRAY_BUFFER = 34962
_ELEMENT_ARRAY_BUFFER = 34963
_FLOAT = 5126
_UINT = 5125


@dataclass(frozen=True, eq=False)
class GlbNode:
    """One node: a name, its translation, a render mesh (positions relative to the
    translation) and JSON ``extras``."""

    name: str
    translation: NDArray[np.float64]
    mesh: SurfaceMesh
    extras: dict[str, Any]


def render_arrays(
    mesh: SurfaceMesh, origin: NDArray[np.float64]
) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.float32], NDArray[np.uint32]]:
    """Indexed render vertices (corners with equal position and attributes shared):
    positions relative to ``origin``, unit normals, UVs, and triangle indices grouped
    by material (ascending)."""
    return _render(mesh, origin)[:4]


def _render(mesh: SurfaceMesh, origin: NDArray[np.float64]) -> tuple[Any, ...]:
    """:func:`_dedupe_kernel.render_vertices` of ``mesh``."""
    n = mesh.triangle_count
    nrm = np.ascontiguousarray(mesh.corner_normals, dtype=np.float32).reshape(n, 3, 3)
    if mesh.corner_uvs is None:
        uv = np.zeros((n, 3, 2), dtype=np.float32)
    else:
        uv = np.ascontiguousarray(mesh.corner_uvs, dtype=np.float32).reshape(n, 3, 2)
    mats = np.ascontiguousarray(mesh.materials, dtype=np.int32)
    if n and (int(mats.min()) < 0):
        raise ValueError("negative material index")
    out: tuple[Any, ...] = render_vertices(
        np.ascontiguousarray(mesh.positions, dtype=np.float64),
        np.ascontiguousarray(mesh.triangles, dtype=np.int32),
        nrm,
        uv,
        mats,
        int(mats.max()) + 1 if n else 0,
        np.ascontiguousarray(origin, dtype=np.float64),
    )
    return out


class _Builder:
    """The binary chunk (a list of buffers, joined once) with its views and accessors."""

    def __init__(self) -> None:
        self.chunks: list[bytes | memoryview] = []
        self.size = 0
        self.views: list[dict[str, Any]] = []
        self.accessors: list[dict[str, Any]] = []

    def add(
        self,
        data: NDArray[Any],
        kind: str,
        ctype: int,
        target: int,
        bounds: tuple[NDArray[Any], NDArray[Any]] | None = None,
    ) -> int:
        """One accessor over ``data`` (4-byte components: every view stays aligned)."""
        raw = np.ascontiguousarray(data).reshape(-1).view(np.uint8).data
        self.views.append(
            {"buffer": 0, "byteOffset": self.size, "byteLength": raw.nbytes, "target": target}
        )
        self.chunks.append(raw)
        self.size += raw.nbytes
        acc: dict[str, Any] = {
            "bufferView": len(self.views) - 1,
            "componentType": ctype,
            "count": int(data.shape[0]),
            "type": kind,
        }
        if bounds is not None:
            acc["min"] = [float(x) for x in bounds[0]]
            acc["max"] = [float(x) for x in bounds[1]]
        self.accessors.append(acc)
        return len(self.accessors) - 1


_COLOURS = [
    (0.80, 0.80, 0.80, 1.0),
    (0.55, 0.35, 0.25, 1.0),
]


def _json(doc: dict[str, Any]) -> bytes:
    """Compact JSON with sorted keys. NaN and infinity are refused: orjson writes them as
    ``null``, so a document with a ``null`` is checked again by the standard encoder."""
    js = orjson.dumps(doc, option=orjson.OPT_SORT_KEYS)
    if b"null" in js:
        json.dumps(doc, allow_nan=False)  # ValueError on a non-finite number
    return js


def write_glb(
    nodes: Sequence[GlbNode], material_names: Sequence[str], interior: int, extras: dict[str, Any]
) -> bytes:
    """The GLB of ``nodes``; material ``interior`` is coloured as a cut surface."""
    b = _Builder()
    gl_nodes: list[dict[str, Any]] = []
    gl_meshes: list[dict[str, Any]] = []
    for node in nodes:
        pos, nrm, uv, tri, sizes, lo, hi = _render(node.mesh, node.translation)
        a_pos = b.add(pos, "VEC3", _FLOAT, _ARRAY_BUFFER, (lo, hi) if len(pos) else None)
        a_nrm = b.add(nrm, "VEC3", _FLOAT, _ARRAY_BUFFER)
        a_uv = b.add(uv, "VEC2", _FLOAT, _ARRAY_BUFFER)
        prims = []
        start = 0
        for m, size in enumerate(sizes.tolist()):
            if not size:
                continue
            a_idx = b.add(
                tri[start : start + size].reshape(-1), "SCALAR", _UINT, _ELEMENT_ARRAY_BUFFER
            )
            start += size
            prims.append(
                {
                    "attributes": {"POSITION": a_pos, "NORMAL": a_nrm, "TEXCOORD_0": a_uv},
                    "indices": a_idx,
                    "material": m,
                    "mode": 4,
                }
            )
        gl_meshes.append({"name": node.name, "primitives": prims})
        gl_nodes.append(
            {
                "name": node.name,
                "mesh": len(gl_meshes) - 1,
                "translation": [float(x) for x in node.translation],
                "extras": node.extras,
            }
        )
    materials = [
        {
            "name": name,
            "pbrMetallicRoughness": {
                "baseColorFactor": list(_COLOURS[1 if i == interior else 0]),
                "metallicFactor": 0.0,
                "roughnessFactor": 0.9,
            },
        }
        for i, name in enumerate(material_names)
    ]
    doc: dict[str, Any] = {
        "asset": {"version": "2.0", "generator": "cleave"},
        "scene": 0,
        "scenes": [{"name": "fracture", "nodes": list(range(len(gl_nodes))), "extras": extras}],
        "nodes": gl_nodes,
        "meshes": gl_meshes,
        "materials": materials,
        "accessors": b.accessors,
        "bufferViews": b.views,
    }
    if b.size:
        doc["buffers"] = [{"byteLength": b.size}]
    else:
        doc.pop("accessors")
        doc.pop("bufferViews")
    js = _json(doc)
    js += b" " * (-len(js) % 4)
    total = 12 + 8 + len(js) + (8 + b.size if b.size else 0)
    parts: list[bytes | memoryview] = [
        struct.pack("<III", 0x46546C67, 2, total),
        struct.pack("<II", len(js), 0x4E4F534A),
        js,
    ]
    if b.size:
        parts += [struct.pack("<II", b.size, 0x004E4942), *b.chunks]
    return b"".join(parts)
