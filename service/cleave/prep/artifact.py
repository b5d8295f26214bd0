"""The prepared-mesh artifact (``.cmesh``), version 2. See ``service/cleave/prep/FORMAT.md``.

Layout, all integers little-endian::

    0   8 bytes   magic  b"CLVMESH\\n"
    8   u32       format version (2)
    12  u32       header length H
    16  H bytes   header: canonical JSON (UTF-8, sorted keys, no spaces)
    ..  padding   zero bytes up to a multiple of 8
    ..  arrays    each at header["arrays"][k]["offset"] from the start of the data block
                  (8-byte aligned), C order, little-endian
    end 32 bytes  SHA-256 of every byte before it

The mesh ID (``mesh_`` + 32 hex digits) is a hash of the source file's SHA-256, the
canonical preparation parameters and the format version, stored in the header.
Version 2 adds the materials (header ``materials``) and their texture images (arrays
``image_offsets`` and ``image_data``: each image's original file bytes).
"""

from __future__ import annotations

import hashlib
import json
import os
import struct
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cleave.errors import MeshFormatError
from cleave.prep.accel import TriangleGrid
from cleave.prep.materials import MaterialSet
from cleave.prep.model import ConvexPiece, PreparedMesh, SurfaceMesh

MAGIC = b"CLVMESH\n"
FORMAT_VERSION = 2
FORMAT_NAME = "cleave.prepared_mesh"
ID_PREFIX = "mesh_"
ID_HEX = 32
MAX_HEADER = 16 << 20
_FIXED = struct.Struct("<8sII")

#: (name, dtype, trailing shape) in file order.
ARRAYS: tuple[tuple[str, str, tuple[int, ...]], ...] = (
    ("positions", "<f8", (3,)),
    ("triangles", "<i4", (3,)),
    ("corner_uvs", "<f4", (3, 2)),
    ("corner_normals", "<f4", (3, 3)),
    ("materials", "<i4", ()),
    ("generated", "|u1", ()),
    ("hull_vertex_offsets", "<i8", ()),
    ("hull_vertices", "<f8", (3,)),
    ("hull_triangle_offsets", "<i8", ()),
    ("hull_triangles", "<i4", (3,)),
    ("grid_origin", "<f8", ()),
    ("grid_cell", "<f8", ()),
    ("grid_dims", "<i8", ()),
    ("grid_starts", "<i8", ()),
    ("grid_items", "<i4", ()),
    ("image_offsets", "<i8", ()),
    ("image_data", "|u1", ()),
)


def mesh_id(source_sha256: str, params: dict[str, Any]) -> str:
    """The prepared-mesh ID for a source hash and preparation parameters."""
    key = canonical_json(
        {"format_version": FORMAT_VERSION, "params": params, "source": source_sha256}
    )
    return ID_PREFIX + hashlib.sha256(key).hexdigest()[:ID_HEX]


def canonical_json(obj: Any) -> bytes:
    """Sorted-key, compact, finite JSON as UTF-8 bytes."""
    try:
        return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False).encode()
    except ValueError as exc:
        raise MeshFormatError(f"prepared-mesh metadata is not finite JSON: {exc}") from exc


def to_bytes(prepared: PreparedMesh) -> bytes:
    """Serialise ``prepared`` canonically (timings — ``seconds``, ``timings`` — are not stored)."""
    s = prepared.surface
    hv = [h.vertices for h in prepared.hulls]
    ht = [h.triangles for h in prepared.hulls]
    grid = prepared.grid
    images = [] if s.material_set is None else [i.data for i in s.material_set.images()]
    values: dict[str, NDArray[Any]] = {
        "positions": s.positions,
        "triangles": s.triangles,
        "corner_uvs": s.corner_uvs if s.corner_uvs is not None else np.zeros((0, 3, 2)),
        "corner_normals": s.corner_normals,
        "materials": s.materials,
        "generated": s.generated.astype(np.uint8),
        "hull_vertex_offsets": np.cumsum([0] + [len(v) for v in hv]),
        "hull_vertices": np.concatenate(hv) if hv else np.zeros((0, 3)),
        "hull_triangle_offsets": np.cumsum([0] + [len(t) for t in ht]),
        "hull_triangles": np.concatenate(ht) if ht else np.zeros((0, 3)),
        "grid_origin": grid.origin if grid else np.zeros(0),
        "grid_cell": grid.cell if grid else np.zeros(0),
        "grid_dims": grid.dims if grid else np.zeros(0),
        "grid_starts": grid.starts if grid else np.zeros(0),
        "grid_items": grid.items if grid else np.zeros(0),
        "image_offsets": np.cumsum([0] + [len(d) for d in images]),
        "image_data": np.frombuffer(b"".join(images), dtype=np.uint8),
    }
    blobs, table, offset = [], [], 0
    for name, dtype, _tail in ARRAYS:
        arr = np.ascontiguousarray(values[name], dtype=dtype)
        raw = arr.tobytes()
        table.append({"name": name, "dtype": dtype, "shape": list(arr.shape), "offset": offset})
        blobs.append(raw + b"\0" * (-len(raw) % 8))
        offset += len(blobs[-1])
    decomposition = {
        k: v for k, v in prepared.decomposition.items() if k not in ("seconds", "timings")
    }
    header = {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "id": prepared.id,
        "volume": prepared.volume,
        "bounds": np.asarray(prepared.bounds).tolist(),
        "material_names": list(s.material_names),
        "has_uvs": s.corner_uvs is not None,
        "materials": None if s.material_set is None else s.material_set.to_json(),
        "diagnosis": prepared.diagnosis,
        "repairs": list(prepared.repairs),
        "decomposition": decomposition,
        "params": prepared.params,
        "source": prepared.source,
        "arrays": table,
    }
    hjson = canonical_json(header)
    head = _FIXED.pack(MAGIC, FORMAT_VERSION, len(hjson)) + hjson
    head += b"\0" * (-len(head) % 8)
    body = head + b"".join(blobs)
    return body + hashlib.sha256(body).digest()


def is_artifact(data: bytes) -> bool:
    """True if ``data`` starts with the prepared-mesh magic bytes."""
    return data[:8] == MAGIC


def read_header(data: bytes) -> dict[str, Any]:
    """Check magic, version and checksum and return the JSON header."""
    if len(data) < _FIXED.size + 32:
        raise MeshFormatError("not a prepared-mesh file: too short")
    magic, version, hlen = _FIXED.unpack_from(data, 0)
    if magic != MAGIC:
        raise MeshFormatError("not a Cleave prepared-mesh file (bad magic bytes)")
    if version != FORMAT_VERSION:
        raise MeshFormatError(
            f"prepared-mesh format version {version} is not supported (this build reads "
            f"{FORMAT_VERSION}); prepare the mesh again"
        )
    if hlen > MAX_HEADER or _FIXED.size + hlen + 32 > len(data):
        raise MeshFormatError("prepared-mesh file is truncated (header runs past the end)")
    if hashlib.sha256(memoryview(data)[:-32]).digest() != data[-32:]:
        raise MeshFormatError("prepared-mesh file is corrupted or truncated (checksum mismatch)")
    try:
        header = json.loads(data[_FIXED.size : _FIXED.size + hlen])
    except (UnicodeDecodeError, ValueError) as exc:
        raise MeshFormatError(f"prepared-mesh header is not valid JSON: {exc}") from exc
    if not isinstance(header, dict) or header.get("format") != FORMAT_NAME:
        raise MeshFormatError("prepared-mesh header does not describe a cleave.prepared_mesh")
    return header


def from_bytes(data: bytes) -> PreparedMesh:
    """Parse a prepared-mesh file (arrays are read-only views of ``data``)."""
    header = read_header(data)
    hlen = _FIXED.unpack_from(data, 0)[2]
    start = _FIXED.size + hlen
    start += -start % 8
    a = _read_arrays(data, header, start, len(data) - 32)
    tcount = len(a["triangles"])
    for name in ("corner_normals", "materials", "generated"):
        if len(a[name]) != tcount:
            raise MeshFormatError(f"prepared-mesh array {name} has the wrong length")
    if tcount and (a["triangles"].min() < 0 or a["triangles"].max() >= len(a["positions"])):
        raise MeshFormatError("prepared-mesh triangles index outside the vertex array")
    surface = SurfaceMesh(
        positions=a["positions"],
        triangles=a["triangles"],
        corner_uvs=a["corner_uvs"] if header.get("has_uvs") else None,
        corner_normals=a["corner_normals"],
        materials=a["materials"],
        generated=a["generated"].view(np.bool_),
        material_names=tuple(str(n) for n in header.get("material_names", ["default"])),
        material_set=_material_set(header, a),
    )
    vo, to = a["hull_vertex_offsets"], a["hull_triangle_offsets"]
    hulls = tuple(
        ConvexPiece(
            vertices=a["hull_vertices"][vo[i] : vo[i + 1]],
            triangles=a["hull_triangles"][to[i] : to[i + 1]],
        )
        for i in range(len(vo) - 1)
    )
    grid = None
    if len(a["grid_dims"]) == 3:
        grid = TriangleGrid(
            origin=a["grid_origin"],
            cell=a["grid_cell"],
            dims=a["grid_dims"],
            starts=a["grid_starts"],
            items=a["grid_items"],
        )
    decomposition = dict(header.get("decomposition", {}))
    return PreparedMesh(
        id=str(header["id"]),
        surface=surface,
        volume=float(header["volume"]),
        bounds=np.asarray(header["bounds"], dtype=np.float64),
        hulls=hulls,
        diagnosis=header.get("diagnosis", {}),
        repairs=tuple(header.get("repairs", ())),
        decomposition=decomposition,
        params=header.get("params", {}),
        source=header.get("source", {}),
        grid=grid,
    )


def _material_set(header: dict[str, Any], a: dict[str, Any]) -> MaterialSet | None:
    """The materials of the header with their images' bytes (copied out of the file)."""
    doc = header.get("materials")
    if doc is None:
        return None
    offsets, data = a["image_offsets"], a["image_data"]
    if len(offsets) == 0:
        offsets = np.zeros(1, dtype=np.int64)
    if offsets[0] != 0 or np.any(np.diff(offsets) < 0) or offsets[-1] != len(data):
        raise MeshFormatError("prepared-mesh image offsets are malformed")
    blobs = [data[offsets[i] : offsets[i + 1]].tobytes() for i in range(len(offsets) - 1)]
    material_set = MaterialSet.from_json(doc, blobs)
    names = header.get("material_names", [])
    if len(material_set.materials) != len(names):
        raise MeshFormatError("prepared-mesh materials do not match the material names")
    return material_set


def _read_arrays(data: bytes, header: dict[str, Any], start: int, end: int) -> dict[str, Any]:
    table = header.get("arrays")
    if not isinstance(table, list) or len(table) != len(ARRAYS):
        raise MeshFormatError("prepared-mesh header has a bad array table")
    out: dict[str, Any] = {}
    for entry, (name, dtype, tail) in zip(table, ARRAYS, strict=True):
        if not isinstance(entry, dict) or entry.get("name") != name or entry.get("dtype") != dtype:
            raise MeshFormatError(f"prepared-mesh array table entry for {name} is malformed")
        shape = entry.get("shape")
        offset = entry.get("offset")
        if (
            not isinstance(shape, list)
            or not all(isinstance(d, int) and d >= 0 for d in shape)
            or tuple(shape[1:]) != tail
            or not isinstance(offset, int)
        ):
            raise MeshFormatError(f"prepared-mesh array {name} has a bad shape or offset")
        count = int(np.prod(shape)) if shape else 1
        nbytes = count * np.dtype(dtype).itemsize
        lo = start + offset
        if offset < 0 or lo + nbytes > end:
            raise MeshFormatError(f"prepared-mesh array {name} runs past the end of the file")
        arr = np.frombuffer(data, dtype=dtype, count=count, offset=lo).reshape(shape)
        out[name] = arr
    return out


def write_artifact(prepared: PreparedMesh, path: str | os.PathLike[str]) -> Path:
    """Write ``prepared`` atomically (temporary file in the same folder, then rename)."""
    target = Path(path)
    data = to_bytes(prepared)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)  # mkstemp creates 0600
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def read_artifact(path: str | os.PathLike[str]) -> PreparedMesh:
    """Load a prepared-mesh file."""
    return from_bytes(Path(path).read_bytes())
