"""Compact GLB output (opt-in): the standard GLB of :mod:`cleave.engine.output.glb`
re-encoded with quantized vertex attributes (``KHR_mesh_quantization``) and meshoptimizer
compression (``EXT_meshopt_compression``), both required by the file.

A post-pass over the standard GLB's JSON and binary chunk; everything but the vertex and
index data stays as it is (node ``extras``, physics, materials, images):

* render meshes: positions as normalized ``SHORT`` (``XYZ`` + padding, 8 bytes) on a grid
  spanning the mesh's bounding box, the dequantization (the box centre and half-size, one
  scale for all axes so normals keep their directions) on a child node that now carries
  the mesh, so the fragment node keeps its exact frame and its ``OMI_physics_body``;
  normals and tangents as normalized ``BYTE`` in meshopt's octahedral filter (within
  about 1° of the float normal); UVs as normalized ``USHORT`` in ``[0, 1]``, ``SHORT`` in
  ``[-1, 1]``, else float32 with a 16-bit mantissa (meshopt's exponential filter);
  vertices in first-use order, triangles in the writer's order (meshopt's vertex cache
  optimizer would save ~5 % more bytes at about the cost of the whole pass), indices
  16-bit where they fit;
* collision shapes (``OMI_physics_shape`` convex meshes): positions stay float32, exact,
  so every shape still covers its fragment; indices 16-bit;
* each kind of stream (one stride, mode and filter) is one buffer view over all meshes,
  its compressed bytes in the GLB's binary chunk and its decoded size in a fallback
  buffer without data (marked ``fallback``), as the extension specifies.

Readers: three.js's ``GLTFLoader`` with ``setMeshoptDecoder(MeshoptDecoder)`` (tested),
Babylon.js, gltfpack, and meshoptimizer's decoders. The Khronos validator reports no
errors but cannot look inside ``EXT_meshopt_compression``. The encoder is meshoptimizer's,
through the ``meshopt`` package (vertex codec version 0, as the extension defines it).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import orjson
from numpy.typing import NDArray

from cleave.errors import CleaveError

try:
    import meshopt  # type: ignore[import-untyped]
except ImportError:  # the encoder comes with the service extra
    meshopt = None

MESHOPT = "EXT_meshopt_compression"
QUANTIZATION = "KHR_mesh_quantization"

_GLB_MAGIC, _JSON, _BIN = 0x46546C67, 0x4E4F534A, 0x004E4942
_BYTE, _UBYTE, _SHORT, _USHORT, _UINT, _FLOAT = 5120, 5121, 5122, 5123, 5125, 5126
_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963
_DTYPES = {_UBYTE: np.uint8, _USHORT: np.uint16, _UINT: np.uint32, _FLOAT: np.float32}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}
_INDEX = {2: np.uint16, 4: np.uint32}
_UNUSED = np.uint32(0xFFFFFFFF)
#: Largest normalized SHORT (the grid's half-width in steps).
_SHORT_STEPS = 32767
_NORMAL_BITS = 8
#: UVs beyond [-1, 1]: float32 with this many mantissa bits (meshopt exponential filter).
_UV_BITS = 16
_UV_EXP_MODE = "SharedVector"


def read_glb(data: bytes) -> tuple[dict[str, Any], bytes]:
    """The JSON document and binary chunk (empty if none) of a GLB."""
    magic, version, total = struct.unpack_from("<III", data)
    if magic != _GLB_MAGIC or version != 2 or total != len(data):
        raise ValueError("not a glTF 2.0 binary")
    length, kind = struct.unpack_from("<II", data, 12)
    if kind != _JSON:
        raise ValueError("the GLB's first chunk is not JSON")
    doc: dict[str, Any] = orjson.loads(data[20 : 20 + length])
    at = 20 + length
    if at + 8 > len(data):
        return doc, b""
    size, kind = struct.unpack_from("<II", data, at)
    if kind != _BIN:
        raise ValueError("the GLB's second chunk is not BIN")
    return doc, data[at + 8 : at + 8 + size]


def write_glb_chunks(doc: dict[str, Any], binary: bytes) -> bytes:
    """A GLB of ``doc`` (compact JSON, sorted keys) and ``binary`` (a multiple of 4 bytes)."""
    js = orjson.dumps(doc, option=orjson.OPT_SORT_KEYS)
    js += b" " * (-len(js) % 4)
    total = 20 + len(js) + (8 + len(binary) if binary else 0)
    parts = [struct.pack("<III", _GLB_MAGIC, 2, total), struct.pack("<II", len(js), _JSON), js]
    if binary:
        parts += [struct.pack("<II", len(binary), _BIN), binary]
    return b"".join(parts)


def compact_glb(glb: bytes) -> bytes:
    """The compact form of a standard Cleave GLB (see the module docstring)."""
    if meshopt is None:
        raise CleaveError("compact output needs the meshopt package: pip install 'cleave[service]'")
    doc, binary = read_glb(glb)
    if not doc.get("meshes"):
        return glb
    reader = _Reader(doc, binary)
    out = _Streams()
    shape_meshes = _shape_meshes(doc)
    drawn = [i for i, node in enumerate(doc["nodes"]) if "mesh" in node]
    for m, mesh in enumerate(doc["meshes"]):
        if m in shape_meshes:
            _shape_mesh(mesh, reader, out)
    render = [m for m in range(len(doc["meshes"])) if m not in shape_meshes]
    boxes = _render_meshes([doc["meshes"][m] for m in render], reader, out)
    transforms = dict(zip(render, boxes, strict=True))
    for i in drawn:
        _place_mesh(doc, i, transforms[doc["nodes"][i]["mesh"]])
    return write_glb_chunks(doc, out.finish(doc, reader))


def _shape_meshes(doc: dict[str, Any]) -> set[int]:
    """The meshes ``OMI_physics_shape`` names as convex shapes."""
    shapes = doc.get("extensions", {}).get("OMI_physics_shape", {}).get("shapes", [])
    return {s["convex"]["mesh"] for s in shapes if "convex" in s}


class _Reader:
    """The standard GLB's accessors as arrays."""

    def __init__(self, doc: dict[str, Any], binary: bytes) -> None:
        self.accessors: list[dict[str, Any]] = doc.get("accessors", [])
        self.views: list[dict[str, Any]] = doc.get("bufferViews", [])
        self.binary = binary

    def array(self, index: int) -> NDArray[Any]:
        """Accessor ``index`` as a (count, width) array (tightly packed in its view)."""
        acc = self.accessors[index]
        view = self.views[acc["bufferView"]]
        dtype = np.dtype(_DTYPES[acc["componentType"]])
        width = _WIDTH[acc["type"]]
        if view.get("byteStride", dtype.itemsize * width) != dtype.itemsize * width:
            raise ValueError("an accessor's elements are not tightly packed")
        start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        flat = np.frombuffer(self.binary, dtype, acc["count"] * width, start)
        return flat.reshape(-1, width)


@dataclass
class _Stream:
    """One compressed buffer view: rows of ``stride`` bytes, its mode and filter."""

    stride: int
    mode: str
    filter: str
    target: int
    parts: list[NDArray[np.uint8]] = field(default_factory=list)
    count: int = 0

    def encoded(self) -> bytes:
        """The stream's rows, meshopt-encoded for its mode (vertex codec version 0)."""
        rows = np.concatenate(self.parts)
        if self.mode == "ATTRIBUTES":
            data: bytes = meshopt.encode_gltf_buffer(rows.reshape(-1, self.stride), self.mode)
        else:
            data = meshopt.encode_gltf_buffer(rows.view(_INDEX[self.stride]), self.mode)
        return data

    def view(self, at: int, length: int, fallback: int) -> dict[str, Any]:
        """The stream's buffer view: decoded at ``fallback`` in the fallback buffer, its
        ``length`` encoded bytes at ``at`` in the binary chunk."""
        ext: dict[str, Any] = {
            "buffer": 0,
            "byteOffset": at,
            "byteLength": length,
            "byteStride": self.stride,
            "count": self.count,
            "mode": self.mode,
        }
        if self.filter != "NONE":
            ext["filter"] = self.filter
        view: dict[str, Any] = {
            "buffer": 1,
            "byteOffset": fallback,
            "byteLength": self.count * self.stride,
            "target": self.target,
            "extensions": {MESHOPT: ext},
        }
        if self.mode == "ATTRIBUTES":
            view["byteStride"] = self.stride
        return view


class _Streams:
    """The compact file's buffer views, one per kind of stream, and its accessors."""

    def __init__(self) -> None:
        self.streams: dict[tuple[int, str, str], _Stream] = {}
        self.accessors: list[dict[str, Any]] = []
        #: (accessor, stream key) of every accessor, its view set by :meth:`finish`
        self._owners: list[tuple[dict[str, Any], tuple[int, str, str]]] = []

    def add(self, rows: NDArray[Any], mode: str, filter: str, accessor: dict[str, Any]) -> int:
        """Append ``rows`` (one row an element) to its stream with ``accessor`` (component
        type, count, type, ...) over them; the accessor's index."""
        data = np.ascontiguousarray(rows)
        stride = data.nbytes // max(len(data), 1)
        target = _ARRAY_BUFFER if mode == "ATTRIBUTES" else _ELEMENT_ARRAY_BUFFER
        key = (stride, mode, filter)
        stream = self.streams.setdefault(key, _Stream(stride, mode, filter, target))
        accessor["byteOffset"] = stream.count * stride
        stream.parts.append(data.view(np.uint8).reshape(-1))
        stream.count += len(data)
        self._owners.append((accessor, key))
        self.accessors.append(accessor)
        return len(self.accessors) - 1

    def finish(self, doc: dict[str, Any], reader: _Reader) -> bytes:
        """Encode the streams, set the document's buffers, views and accessors, and
        return the binary chunk (compressed streams, then the images as they were)."""
        views: list[dict[str, Any]] = []
        chunks: list[bytes] = []
        size = fallback = 0
        index: dict[tuple[int, str, str], int] = {}
        for key, stream in self.streams.items():
            encoded = stream.encoded()
            index[key] = len(views)
            views.append(stream.view(size, len(encoded), fallback))
            chunks.append(encoded + b"\0" * (-len(encoded) % 4))
            size += len(chunks[-1])
            fallback += stream.count * stream.stride
            fallback += -fallback % 4
        for accessor, key in self._owners:
            accessor["bufferView"] = index[key]
        size = _copy_images(doc, reader, views, chunks, size)
        doc["accessors"] = self.accessors
        doc["bufferViews"] = views
        doc["buffers"] = [
            {"byteLength": size},
            {"byteLength": fallback, "extensions": {MESHOPT: {"fallback": True}}},
        ]
        for name in ("extensionsUsed", "extensionsRequired"):
            doc[name] = sorted({*doc.get(name, []), MESHOPT, QUANTIZATION})
        return b"".join(chunks)


def _copy_images(
    doc: dict[str, Any],
    reader: _Reader,
    views: list[dict[str, Any]],
    chunks: list[bytes],
    size: int,
) -> int:
    """Copy every image's bytes (already PNG / JPEG) into the chunk at ``size`` with a
    plain view; the chunk's new size."""
    for image in doc.get("images", []):
        if "bufferView" not in image:
            continue
        old = reader.views[image["bufferView"]]
        start = old.get("byteOffset", 0)
        data = reader.binary[start : start + old["byteLength"]]
        image["bufferView"] = len(views)
        views.append({"buffer": 0, "byteOffset": size, "byteLength": len(data)})
        chunks.append(data + b"\0" * (-len(data) % 4))
        size += len(chunks[-1])
    return size


def _fetch_order(
    indices: list[NDArray[np.uint32]],
) -> tuple[list[NDArray[np.uint32]], NDArray[np.intp]]:
    """Vertices renumbered in first-use order over ``indices`` (each a primitive's, flat):
    the new index lists, and the old vertex of each new one (unused vertices dropped)."""
    joined = np.concatenate(indices)
    renumbered, remap, unique = meshopt.reorder_mesh(joined, False, False)
    used = np.flatnonzero(remap != _UNUSED)
    old = np.empty(unique, dtype=np.intp)
    old[remap[used]] = used
    cuts = np.cumsum([len(i) for i in indices])[:-1]
    return [np.asarray(p, dtype=np.uint32) for p in np.split(renumbered, cuts)], old


def _index_rows(indices: NDArray[np.uint32], vertices: int) -> tuple[NDArray[Any], int]:
    """Indices as 16-bit when ``vertices`` fit, else 32-bit, with their component type."""
    if vertices <= 0xFFFF:
        return indices.astype(np.uint16), _USHORT
    return indices, _UINT


def _add_indices(out: _Streams, indices: NDArray[np.uint32], vertices: int) -> int:
    """An index accessor over ``indices`` (a triangle list) in a ``TRIANGLES`` stream."""
    rows, ctype = _index_rows(indices, vertices)
    accessor = {"componentType": ctype, "count": len(rows), "type": "SCALAR"}
    return out.add(rows, "TRIANGLES", "NONE", accessor)


def _shape_mesh(mesh: dict[str, Any], reader: _Reader, out: _Streams) -> None:
    """A collision shape's primitive re-encoded as it is: float32 positions (exact, their
    bounds as before) and 16-bit triangles (a shape has at most 255 vertices)."""
    for prim in mesh["primitives"]:
        a_pos = prim["attributes"]["POSITION"]
        positions = reader.array(a_pos)
        indices = reader.array(prim["indices"]).reshape(-1)
        accessor = {k: reader.accessors[a_pos][k] for k in ("count", "type", "min", "max")}
        accessor["componentType"] = _FLOAT
        prim["attributes"] = {"POSITION": out.add(positions, "ATTRIBUTES", "NONE", accessor)}
        prim["indices"] = _add_indices(out, indices, len(positions))


def _render_meshes(
    meshes: list[dict[str, Any]], reader: _Reader, out: _Streams
) -> list[list[float] | None]:
    """Render meshes re-encoded (quantized attributes, vertices in first-use order,
    shared by each mesh's primitives as before), every attribute encoded for all meshes
    at once; each mesh's position dequantization ``[cx, cy, cz, half]`` (``None``: no
    primitives)."""
    gathered = _Gathered()
    for k, mesh in enumerate(meshes):
        gathered.add(k, mesh["primitives"], reader)
    encoded: dict[tuple[int, str], int] = {}
    transforms: list[list[float] | None] = [None] * len(meshes)
    for name, arrays in gathered.values.items():
        owners = gathered.owners[name]
        if name == "POSITION":
            accessors, boxes = _positions(arrays, out)
            for k, box in zip(owners, boxes, strict=True):
                transforms[k] = box
        elif name in ("NORMAL", "TANGENT"):
            accessors = _unit_vectors(arrays, name == "TANGENT", out)
        elif name.startswith("TEXCOORD_"):
            accessors = _uvs(arrays, out)
        else:
            accessors = [out.add(a, "ATTRIBUTES", "NONE", _float_accessor(a)) for a in arrays]
        encoded |= {(k, name): a for k, a in zip(owners, accessors, strict=True)}
    for k, mesh in enumerate(meshes):
        triangles, count = gathered.triangles.get(k, ([], 0))
        for prim, indices in zip(mesh["primitives"], triangles, strict=True):
            prim["attributes"] = {name: encoded[k, name] for name in prim["attributes"]}
            prim["indices"] = _add_indices(out, indices, count)
    return transforms


@dataclass
class _Gathered:
    """The render meshes' vertices in their new order: per attribute the rows of the
    meshes that have it (``owners``: their positions), per mesh its primitives' new
    indices and vertex count."""

    values: dict[str, list[NDArray[Any]]] = field(default_factory=dict)
    owners: dict[str, list[int]] = field(default_factory=dict)
    triangles: dict[int, tuple[list[NDArray[np.uint32]], int]] = field(default_factory=dict)

    def add(self, k: int, prims: list[dict[str, Any]], reader: _Reader) -> None:
        """Mesh ``k`` (its ``prims``), vertices renumbered in first-use order."""
        if not prims:
            return
        new, old = _fetch_order([reader.array(p["indices"]).reshape(-1) for p in prims])
        self.triangles[k] = new, len(old)
        for name in sorted({n for p in prims for n in p["attributes"]}):
            self.values.setdefault(name, []).append(reader.array(_first(prims, name))[old])
            self.owners.setdefault(name, []).append(k)


def _first(prims: list[dict[str, Any]], name: str) -> int:
    """The accessor the first primitive with attribute ``name`` has for it (the writer
    shares a mesh's vertex attributes between its primitives)."""
    found = {p["attributes"][name] for p in prims if name in p["attributes"]}
    if len(found) != 1:
        raise ValueError(f"the primitives of a mesh do not share one {name} accessor")
    return int(found.pop())


def _float_accessor(values: NDArray[np.float32]) -> dict[str, Any]:
    return {"componentType": _FLOAT, "count": len(values), "type": f"VEC{values.shape[1]}"}


def _starts(arrays: list[NDArray[Any]]) -> tuple[list[int], NDArray[np.intp]]:
    """The lengths of ``arrays`` and where each starts in their concatenation."""
    counts = [len(a) for a in arrays]
    return counts, np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.intp)


def _positions(
    arrays: list[NDArray[np.float32]], out: _Streams
) -> tuple[list[int], list[list[float]]]:
    """Each mesh's positions as normalized SHORT on its bounding box's grid (one scale
    for all axes); the accessors and each ``[cx, cy, cz, half]`` (``p = c + half * q /
    32767``)."""
    counts, starts = _starts(arrays)
    p = np.concatenate(arrays).astype(np.float64)
    lo, hi = np.minimum.reduceat(p, starts), np.maximum.reduceat(p, starts)
    centre = 0.5 * (lo + hi)
    half = 0.5 * np.max(hi - lo, axis=1)
    half[half == 0] = 1.0
    steps = np.repeat(_SHORT_STEPS / half, counts)[:, None]
    q = np.rint((p - np.repeat(centre, counts, axis=0)) * steps)
    rows = np.zeros((len(p), 4), dtype=np.int16)
    rows[:, :3] = np.clip(q, -_SHORT_STEPS, _SHORT_STEPS)
    q_lo = np.minimum.reduceat(rows[:, :3], starts).tolist()
    q_hi = np.maximum.reduceat(rows[:, :3], starts).tolist()
    accessors = []
    for k, (at, n) in enumerate(zip(starts.tolist(), counts, strict=True)):
        accessor = {
            "componentType": _SHORT,
            "normalized": True,
            "count": n,
            "type": "VEC3",
            "min": q_lo[k],
            "max": q_hi[k],
        }
        accessors.append(out.add(rows[at : at + n], "ATTRIBUTES", "NONE", accessor))
    boxes = [[*c, h] for c, h in zip(centre.tolist(), half.tolist(), strict=True)]
    return accessors, boxes


def _unit_vectors(arrays: list[NDArray[np.float32]], tangent: bool, out: _Streams) -> list[int]:
    """Normals (or tangents, ``w`` the handedness) as normalized BYTE in meshoptimizer's
    octahedral filter (4 bytes a vertex)."""
    counts, starts = _starts(arrays)
    values = np.concatenate(arrays)
    xyzw = np.zeros((len(values), 4), dtype=np.float32)
    xyzw[:, : values.shape[1]] = values
    rows = meshopt.encode_filter_oct(xyzw, 4, _NORMAL_BITS)
    kind = "VEC4" if tangent else "VEC3"
    return [
        out.add(
            rows[at : at + n],
            "ATTRIBUTES",
            "OCTAHEDRAL",
            {"componentType": _BYTE, "normalized": True, "count": n, "type": kind},
        )
        for at, n in zip(starts.tolist(), counts, strict=True)
    ]


def _uvs(arrays: list[NDArray[np.float32]], out: _Streams) -> list[int]:
    """Each mesh's UVs as normalized USHORT in ``[0, 1]``, normalized SHORT in
    ``[-1, 1]``, else float32 with a 16-bit mantissa (meshopt's exponential filter)."""
    _, starts = _starts(arrays)
    values = np.concatenate(arrays)
    lo = np.minimum.reduceat(values.min(axis=1), starts)
    hi = np.maximum.reduceat(values.max(axis=1), starts)
    kinds = np.where((lo >= 0) & (hi <= 1), 0, np.where((lo >= -1) & (hi <= 1), 1, 2))
    encoded: dict[int, Any] = {}
    for kind in np.unique(kinds).tolist():
        chosen = [a for a, k in zip(arrays, kinds.tolist(), strict=True) if k == kind]
        encoded[kind] = _uv_rows(kind, np.concatenate(chosen)), 0
    accessors = []
    for a, kind in zip(arrays, kinds.tolist(), strict=True):
        (rows, ctype, filter), at = encoded[kind]
        encoded[kind] = (rows, ctype, filter), at + len(a)
        accessor: dict[str, Any] = {"componentType": ctype, "count": len(a), "type": "VEC2"}
        if ctype != _FLOAT:
            accessor["normalized"] = True
        accessors.append(out.add(rows[at : at + len(a)], "ATTRIBUTES", filter, accessor))
    return accessors


def _uv_rows(kind: int, values: NDArray[np.float32]) -> tuple[NDArray[Any], int, str]:
    """UV rows of one kind (0: ``[0, 1]``, 1: ``[-1, 1]``, 2: beyond), their component
    type and filter."""
    if kind == 0:
        return np.rint(values.astype(np.float64) * 65535.0).astype(np.uint16), _USHORT, "NONE"
    if kind == 1:
        scaled = values.astype(np.float64) * float(_SHORT_STEPS)
        return np.rint(scaled).astype(np.int16), _SHORT, "NONE"
    rows = meshopt.encode_filter_exp(values, _UV_BITS, _UV_EXP_MODE)
    return rows, _FLOAT, "EXPONENTIAL"


def _place_mesh(doc: dict[str, Any], index: int, transform: list[float] | None) -> None:
    """Move node ``index``'s mesh onto a new child node with the positions'
    dequantization, so the node's own frame (and its rigid body) stays exact."""
    node = doc["nodes"][index]
    mesh = node.pop("mesh")
    child: dict[str, Any] = {"name": f"{node.get('name', 'node')}_mesh", "mesh": mesh}
    if transform is not None:
        child["translation"] = transform[:3]
        child["scale"] = [transform[3]] * 3
    doc["nodes"].append(child)
    node["children"] = [len(doc["nodes"]) - 1, *node.get("children", [])]
