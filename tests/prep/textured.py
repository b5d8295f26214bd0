"""Textured test assets built in code: PNG / JPEG images, a textured box as a GLB written
by hand (every glTF material feature Cleave keeps), an OBJ box with UVs, GLB reading."""

from __future__ import annotations

import io
import json
import struct
from typing import Any

import numpy as np
from PIL import Image

#: The box's faces: outward normal and the 3D direction of increasing u; v (glTF: down
#: the image) runs along ``cross(normal, u)``.
FACES = (
    ((1, 0, 0), (0, 1, 0)),
    ((-1, 0, 0), (0, 0, 1)),
    ((0, 1, 0), (0, 0, 1)),
    ((0, -1, 0), (1, 0, 0)),
    ((0, 0, 1), (1, 0, 0)),
    ((0, 0, -1), (0, 1, 0)),
)


def png(size: tuple[int, int] = (16, 8), seed: int = 0, mode: str = "RGB") -> bytes:
    """A small deterministic PNG (a gradient plus a seed-dependent pattern)."""
    return _image(size, seed, mode, "PNG")


def jpeg(size: tuple[int, int] = (16, 16), seed: int = 0) -> bytes:
    """A small deterministic JPEG."""
    return _image(size, seed, "RGB", "JPEG")


def _image(size: tuple[int, int], seed: int, mode: str, fmt: str) -> bytes:
    w, h = size
    y, x = np.mgrid[0:h, 0:w]
    channels = 1 if mode == "L" else len(mode)
    data = np.stack([(x * 13 + y * 7 * (c + 1) + seed * 31) % 256 for c in range(channels)], -1)
    img = Image.fromarray(data.astype(np.uint8).squeeze(), mode)
    buf = io.BytesIO()
    img.save(buf, fmt)
    return buf.getvalue()


def box_geometry(size: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A box of side ``size`` centred at the origin, four vertices per face: positions,
    normals, glTF UVs (each face spans [0, 1]²) and triangles (outward, face by face)."""
    pos, nrm, uv, tri = [], [], [], []
    for n, u in FACES:
        n_, u_ = np.array(n, float), np.array(u, float)
        v_ = np.cross(n_, u_)
        base = len(pos)
        for s, t in ((0, 0), (1, 0), (1, 1), (0, 1)):
            pos.append(size * (0.5 * n_ + (s - 0.5) * u_ + (t - 0.5) * v_))
            nrm.append(n_)
            uv.append((s, t))
        tri += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return (
        np.array(pos, np.float32),
        np.array(nrm, np.float32),
        np.array(uv, np.float32),
        np.array(tri, np.uint32),
    )


def box_glb(
    materials: list[dict[str, Any]],
    textures: list[dict[str, Any]] | None = None,
    samplers: list[dict[str, Any]] | None = None,
    images: list[tuple[bytes, str]] | None = None,
    face_materials: tuple[int, ...] = (0, 0, 0, 0, 0, 0),
) -> bytes:
    """A GLB of the box with a primitive per material of ``face_materials`` (one material
    index per face), and the given materials, textures, samplers and embedded images."""
    pos, nrm, uv, tri = box_geometry()
    chunk = bytearray()
    views: list[dict[str, Any]] = []
    accessors: list[dict[str, Any]] = []

    def view(data: bytes, target: int | None = None) -> int:
        while len(chunk) % 4:
            chunk.append(0)
        entry: dict[str, Any] = {"buffer": 0, "byteOffset": len(chunk), "byteLength": len(data)}
        if target is not None:
            entry["target"] = target
        chunk.extend(data)
        views.append(entry)
        return len(views) - 1

    def accessor(arr: np.ndarray, kind: str, ctype: int, target: int) -> int:
        acc: dict[str, Any] = {
            "bufferView": view(arr.tobytes(), target),
            "componentType": ctype,
            "count": len(arr),
            "type": kind,
        }
        if kind == "VEC3" and target == 34962:
            acc["min"], acc["max"] = arr.min(0).tolist(), arr.max(0).tolist()
        accessors.append(acc)
        return len(accessors) - 1

    attributes = {
        "POSITION": accessor(pos, "VEC3", 5126, 34962),
        "NORMAL": accessor(nrm, "VEC3", 5126, 34962),
        "TEXCOORD_0": accessor(uv, "VEC2", 5126, 34962),
    }
    prims = []
    for m in sorted(set(face_materials)):
        rows = [2 * f + k for f, fm in enumerate(face_materials) if fm == m for k in (0, 1)]
        idx = accessor(tri[rows].reshape(-1), "SCALAR", 5125, 34963)
        prims.append({"attributes": attributes, "indices": idx, "material": m})
    doc: dict[str, Any] = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": "box"}],
        "meshes": [{"name": "box", "primitives": prims}],
        "materials": materials,
        "accessors": accessors,
    }
    if images:
        doc["images"] = [{"bufferView": view(d), "mimeType": mime} for d, mime in images]
    if textures:
        doc["textures"] = textures
    if samplers:
        doc["samplers"] = samplers
    doc["bufferViews"] = views
    while len(chunk) % 4:
        chunk.append(0)
    doc["buffers"] = [{"byteLength": len(chunk)}]
    return glb_bytes(doc, bytes(chunk))


def glb_bytes(doc: dict[str, Any], chunk: bytes) -> bytes:
    """A GLB container of a document and its binary chunk."""
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    body = struct.pack("<II", len(js), 0x4E4F534A) + js
    body += struct.pack("<II", len(chunk), 0x004E4942) + chunk
    return struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body


def read_glb(data: bytes) -> tuple[dict[str, Any], bytes]:
    """A GLB's JSON document and binary chunk."""
    magic, version, length = struct.unpack_from("<III", data, 0)
    assert (magic, version, length) == (0x46546C67, 2, len(data))
    size, kind = struct.unpack_from("<II", data, 12)
    assert kind == 0x4E4F534A
    doc: dict[str, Any] = json.loads(data[20 : 20 + size])
    at = 20 + size
    bsize, bkind = struct.unpack_from("<II", data, at)
    assert bkind == 0x004E4942
    return doc, data[at + 8 : at + 8 + bsize]


def view_bytes(doc: dict[str, Any], chunk: bytes, view: int) -> bytes:
    """The bytes of buffer view ``view``."""
    v = doc["bufferViews"][view]
    start = v.get("byteOffset", 0)
    return chunk[start : start + v["byteLength"]]


def accessor_array(doc: dict[str, Any], chunk: bytes, index: int) -> np.ndarray:
    """Accessor ``index`` (float32 or uint32, tightly packed) as an array."""
    acc = doc["accessors"][index]
    width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}[acc["type"]]
    dtype = {5126: np.float32, 5125: np.uint32}[acc["componentType"]]
    v = doc["bufferViews"][acc["bufferView"]]
    start = v.get("byteOffset", 0) + acc.get("byteOffset", 0)
    arr = np.frombuffer(chunk, dtype=dtype, count=acc["count"] * width, offset=start)
    return arr.reshape(acc["count"], width) if width > 1 else arr


def box_obj(mtllib: str | None, material: str | None) -> bytes:
    """The box as OBJ text with UVs (OBJ's v up: ``1 - v`` of the glTF UVs)."""
    pos, _nrm, uv, tri = box_geometry()
    lines = [f"mtllib {mtllib}"] if mtllib else []
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in pos]
    lines += [f"vt {u:.6f} {1 - v:.6f}" for u, v in uv]
    if material:
        lines.append(f"usemtl {material}")
    lines += [f"f {a + 1}/{a + 1} {b + 1}/{b + 1} {c + 1}/{c + 1}" for a, b, c in tri]
    return ("\n".join(lines) + "\n").encode()
