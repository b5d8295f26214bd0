"""A minimal, byte-deterministic glTF 2.0 binary (GLB) writer: one node per fragment,
one primitive per material, physics data in node ``extras``."""

from __future__ import annotations

import json
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cleave.engine._dedupe_kernel import dedupe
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
    positions relative to ``origin``, unit normals, UVs, and triangle indices."""
    tri = np.asarray(mesh.triangles, dtype=np.int64)
    n = len(tri)
    nrm = np.array(mesh.corner_normals, dtype=np.float32).reshape(-1, 3)
    len2 = np.einsum("ij,ij->i", nrm, nrm)
    bad = ~(len2 > 1e-12)
    if bad.any():
        c = mesh.positions[tri]
        g = np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
        g /= np.maximum(np.linalg.norm(g, axis=1), 1e-300)[:, None]
        nrm[bad] = np.repeat(g, 3, axis=0)[bad].astype(np.float32)
        len2 = np.einsum("ij,ij->i", nrm, nrm)
        still = ~(len2 > 1e-12)
        nrm[still] = (0.0, 0.0, 1.0)
        len2[still] = 1.0
    off = np.abs(len2 - 1.0) > 1e-6
    if off.any():  # renormalise only what is not unit already
        nn = nrm[off].astype(np.float64)
        nrm[off] = (nn / np.sqrt(np.einsum("ij,ij->i", nn, nn))[:, None]).astype(np.float32)
    if mesh.corner_uvs is None:
        uv = np.zeros((3 * n, 2), dtype=np.float32)
    else:
        uv = np.asarray(mesh.corner_uvs, dtype=np.float32).reshape(-1, 2)
    pidx = tri.reshape(-1).astype(np.int64)
    attrs = np.ascontiguousarray(np.column_stack([nrm, uv]))  # (3n, 5) float32
    src, corner_vertex = dedupe(pidx, attrs.view(np.uint32))
    pos = (mesh.positions[pidx[src]] - origin).astype(np.float32)
    return pos, nrm[src], uv[src], corner_vertex.reshape(-1, 3).astype(np.uint32)


class _Builder:
    def __init__(self) -> None:
        self.blob = bytearray()
        self.views: list[dict[str, Any]] = []
        self.accessors: list[dict[str, Any]] = []

    def add(self, data: NDArray[Any], kind: str, ctype: int, target: int, minmax: bool) -> int:
        raw = np.ascontiguousarray(data).tobytes()
        while len(self.blob) % 4:
            self.blob.append(0)
        self.views.append(
            {"buffer": 0, "byteOffset": len(self.blob), "byteLength": len(raw), "target": target}
        )
        self.blob.extend(raw)
        acc: dict[str, Any] = {
            "bufferView": len(self.views) - 1,
            "componentType": ctype,
            "count": int(data.shape[0]),
            "type": kind,
        }
        if minmax:
            acc["min"] = [float(x) for x in data.min(axis=0)]
            acc["max"] = [float(x) for x in data.max(axis=0)]
        self.accessors.append(acc)
        return len(self.accessors) - 1


_COLOURS = [
    (0.80, 0.80, 0.80, 1.0),
    (0.55, 0.35, 0.25, 1.0),
]


def write_glb(
    nodes: Sequence[GlbNode], material_names: Sequence[str], interior: int, extras: dict[str, Any]
) -> bytes:
    """The GLB of ``nodes``; material ``interior`` is coloured as a cut surface."""
    b = _Builder()
    gl_nodes: list[dict[str, Any]] = []
    gl_meshes: list[dict[str, Any]] = []
    for node in nodes:
        pos, nrm, uv, tri = render_arrays(node.mesh, node.translation)
        a_pos = b.add(pos, "VEC3", _FLOAT, _ARRAY_BUFFER, True)
        a_nrm = b.add(nrm, "VEC3", _FLOAT, _ARRAY_BUFFER, False)
        a_uv = b.add(uv, "VEC2", _FLOAT, _ARRAY_BUFFER, False)
        mats = np.asarray(node.mesh.materials)
        prims = []
        for m in np.unique(mats):
            idx = tri[mats == m].reshape(-1)
            a_idx = b.add(idx, "SCALAR", _UINT, _ELEMENT_ARRAY_BUFFER, False)
            prims.append(
                {
                    "attributes": {"POSITION": a_pos, "NORMAL": a_nrm, "TEXCOORD_0": a_uv},
                    "indices": a_idx,
                    "material": int(m),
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
    while len(b.blob) % 4:
        b.blob.append(0)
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
    if b.blob:
        doc["buffers"] = [{"byteLength": len(b.blob)}]
    else:
        doc.pop("accessors")
        doc.pop("bufferViews")
    js = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=False).encode()
    js += b" " * (-len(js) % 4)
    out = bytearray()
    total = 12 + 8 + len(js) + (8 + len(b.blob) if b.blob else 0)
    out += struct.pack("<III", 0x46546C67, 2, total)
    out += struct.pack("<II", len(js), 0x4E4F534A) + js
    if b.blob:
        out += struct.pack("<II", len(b.blob), 0x004E4942) + bytes(b.blob)
    return bytes(out)
