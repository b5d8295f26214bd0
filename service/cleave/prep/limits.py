"""Size limits, checked before any heavy work (parsing, repair, decomposition)."""

from __future__ import annotations

import json
import re
import struct
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cleave.errors import MeshError, MeshFormatError, MeshLimitError

DEFAULT_MAX_FILE_BYTES = 64 * 1024 * 1024
DEFAULT_MAX_TRIANGLES = 1_000_000

#: Coordinate range a mesh must fit (mesh units; the API's impact points have the same
#: bound): far from floating-point overflow in products of lengths (areas, volumes,
#: inertia) anywhere in preparation or the engine.
MAX_COORDINATE = 1e9
#: Smallest accepted size (largest bounding-box side, mesh units): far from underflow in
#: those products (a side of 1e-6 makes volumes of 1e-18 and inertia of 1e-30).
MIN_EXTENT = 1e-6
#: Smallest accepted size relative to the largest coordinate magnitude: coordinates of a
#: speck far from the origin keep too few significant bits to cut (1e-9 ~ 2^-30 leaves
#: about 23 of float64's 53 bits within the object).
MIN_RELATIVE_EXTENT = 1e-9


@dataclass(frozen=True)
class Limits:
    """Configurable input limits: file size in bytes and triangle count."""

    max_file_bytes: int = DEFAULT_MAX_FILE_BYTES
    max_triangles: int = DEFAULT_MAX_TRIANGLES

    def check_file_size(self, size: int) -> None:
        """Raise :class:`MeshLimitError` if a file of ``size`` bytes is over the limit."""
        if size > self.max_file_bytes:
            raise MeshLimitError(
                f"mesh file is {size} bytes, over the limit of {self.max_file_bytes} bytes"
            )

    def check_triangles(self, count: int) -> None:
        """Raise :class:`MeshLimitError` if ``count`` triangles is over the limit."""
        if count > self.max_triangles:
            raise MeshLimitError(
                f"mesh has {count} triangles, over the limit of {self.max_triangles}"
            )


def check_coordinates(vertices: NDArray[np.float64]) -> None:
    """Refuse vertex coordinates the arithmetic cannot take (:class:`MeshError`, 422):
    non-finite, beyond :data:`MAX_COORDINATE`, a size below :data:`MIN_EXTENT` or below
    :data:`MIN_RELATIVE_EXTENT` of the coordinates' magnitude."""
    v = np.asarray(vertices, np.float64).reshape(-1, 3)
    if len(v) == 0:
        return
    if not np.all(np.isfinite(v)):
        raise MeshFormatError("malformed mesh: vertex coordinates contain NaN or infinity")
    magnitude = float(np.max(np.abs(v)))
    if magnitude > MAX_COORDINATE:
        raise MeshError(
            f"vertex coordinates reach {magnitude:.3g}, beyond the supported range of "
            f"±{MAX_COORDINATE:g} mesh units; scale the mesh down (or re-centre it)"
        )
    size = float(np.max(v.max(axis=0) - v.min(axis=0)))
    if size < MIN_EXTENT:
        raise MeshError(
            f"the mesh is {size:.3g} mesh units across, below the supported minimum of "
            f"{MIN_EXTENT:g}; scale the mesh up"
        )
    if size < MIN_RELATIVE_EXTENT * magnitude:
        raise MeshError(
            f"the mesh is {size:.3g} mesh units across but {magnitude:.3g} from the origin: "
            f"below {MIN_RELATIVE_EXTENT:g} of its distance, its coordinates keep too few "
            "significant digits; re-centre it near the origin"
        )


#: Most structural characters (``[ { , :``) in a glTF's JSON: a scene of thousands of
#: nodes, meshes and accessors has far fewer; the geometry itself is in the buffers.
MAX_GLTF_JSON_VALUES = 2_000_000

_PLY_FACE = re.compile(rb"^element\s+face\s+(\d+)\s*$", re.MULTILINE)
_MAX_HEADER = 1 << 16


def estimate_triangles(data: bytes, fmt: str) -> int:
    """A cheap upper-bound-ish triangle count read from headers or line counts.

    OBJ: polygon lines (each at least one triangle); STL: the binary header count or the
    ``facet`` keywords; PLY: the ``element face`` count; glTF/GLB: index accessor counts / 3.
    Raises :class:`MeshFormatError` for a header that is implausible for the file size.
    """
    if fmt == "obj":
        data = obj_as_utf8(data)
        return data.count(b"\nf ") + data.startswith(b"f ") + data.count(b"\nf\t")
    if fmt == "stl":
        if data[:5].lower() == b"solid" and b"facet" in data[:4096]:
            return data.count(b"facet normal")
        if len(data) < 84:
            raise MeshFormatError(f"truncated binary STL: {len(data)} bytes, header needs 84")
        (count,) = struct.unpack_from("<I", data, 80)
        if 84 + 50 * count > len(data):
            raise MeshFormatError(
                f"truncated binary STL: header declares {count} triangles "
                f"({84 + 50 * count} bytes) but the file has {len(data)} bytes"
            )
        return int(count)
    if fmt == "ply":
        end = data.find(b"end_header")
        if end < 0:
            if len(data) > _MAX_HEADER:
                raise MeshFormatError("PLY header is over 64 KiB or lacks 'end_header'")
            raise MeshFormatError("truncated PLY file: no 'end_header'")
        if end > _MAX_HEADER:
            raise MeshFormatError(f"PLY header is {end} bytes, over the 64 KiB limit")
        match = _PLY_FACE.search(data[:end])
        return int(match.group(1)) if match else 0
    if fmt in ("glb", "gltf"):
        return _gltf_triangles(data, fmt)
    return 0


def _gltf_triangles(data: bytes, fmt: str) -> int:
    return _indexed_triangles(_gltf_document(_gltf_json(data, fmt)))


def _gltf_json(data: bytes, fmt: str) -> bytes:
    """The JSON of a ``.gltf`` file or of a GLB's first chunk."""
    if fmt != "glb":
        return data
    if len(data) < 20:
        raise MeshFormatError(f"truncated GLB: {len(data)} bytes, header needs 20")
    _magic, _version, length, chunk_len, _chunk_type = struct.unpack_from("<4sIIII", data, 0)
    if length > len(data) or 20 + chunk_len > len(data):
        raise MeshFormatError(
            f"truncated GLB: header declares {max(length, 20 + chunk_len)} bytes "
            f"but the file has {len(data)}"
        )
    return data[20 : 20 + chunk_len]


def _gltf_document(raw: bytes) -> dict[str, object]:
    """The parsed glTF JSON, refused before parsing if it has too many values."""
    values = sum(raw.count(c) for c in (b"[", b"{", b",", b":"))
    if values > MAX_GLTF_JSON_VALUES:  # counted in a few ms; parsing them takes seconds
        raise MeshLimitError(
            f"the glTF JSON has {values} values, over the limit of {MAX_GLTF_JSON_VALUES} "
            "(geometry belongs in buffers)"
        )
    try:
        doc = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise MeshFormatError(f"malformed glTF JSON: {' '.join(str(exc).split())[:120]}") from exc
    except RecursionError:
        raise MeshFormatError("malformed glTF JSON: it is nested too deeply") from None
    if not isinstance(doc, dict):
        raise MeshFormatError("malformed glTF JSON: the document is not an object")
    return doc


def _indexed_triangles(doc: dict[str, object]) -> int:
    """The triangles of the document's indexed primitives (index count // 3)."""
    # Every member is checked for its type: a wrong-typed one counts nothing here (the
    # importer refuses it later with a proper message).
    accessors = _members(doc, "accessors")
    total = 0
    for mesh in _members(doc, "meshes"):
        if not isinstance(mesh, dict):
            continue
        for prim in _members(mesh, "primitives"):
            total += _primitive_triangles(prim, accessors)
    return total


def _primitive_triangles(prim: object, accessors: list[object]) -> int:
    """Index count // 3 of one primitive; 0 if it has no valid index accessor."""
    index = prim.get("indices") if isinstance(prim, dict) else None
    if isinstance(index, bool) or not isinstance(index, int):
        return 0
    accessor = accessors[index] if 0 <= index < len(accessors) else None
    count = accessor.get("count", 0) if isinstance(accessor, dict) else 0
    if isinstance(count, int) and not isinstance(count, bool) and count > 0:
        return count // 3
    return 0


def _members(obj: dict[str, object], key: str) -> list[object]:
    """``obj[key]`` if it is a JSON array, else an empty list."""
    value = obj.get(key)
    return value if isinstance(value, list) else []


_BOMS: tuple[tuple[bytes, str], ...] = (
    (b"\xef\xbb\xbf", "utf-8"),
    (b"\xff\xfe\x00\x00", "utf-32-le"),
    (b"\x00\x00\xfe\xff", "utf-32-be"),
    (b"\xff\xfe", "utf-16-le"),
    (b"\xfe\xff", "utf-16-be"),
)


def obj_as_utf8(data: bytes) -> bytes:
    """An OBJ's text as UTF-8, whatever encoding it came in.

    OBJ is ASCII except for names and comments, which tools write in UTF-8, Latin-1 /
    Windows-1252 or UTF-16. A byte-order mark decides (and is dropped); text with NUL
    bytes and no mark is UTF-16 (the side the NULs are on says the byte order); valid
    UTF-8 is kept as it is; anything else is read as Windows-1252, else Latin-1 (which
    maps every byte). Raises :class:`MeshFormatError` for text that none of these reads.
    """
    for bom, encoding in _BOMS:
        if data.startswith(bom):
            return _transcode(data[len(bom) :], encoding)
    head = data[:4096]
    if b"\x00" in head:
        even, odd = head[0::2].count(0), head[1::2].count(0)
        return _transcode(data, "utf-16-le" if odd >= even else "utf-16-be")
    try:
        data.decode("utf-8")
    except UnicodeDecodeError:
        try:
            return data.decode("cp1252").encode("utf-8")
        except UnicodeDecodeError:
            return data.decode("latin-1").encode("utf-8")
    return data


def _transcode(data: bytes, encoding: str) -> bytes:
    try:
        text = data.decode(encoding)
    except UnicodeDecodeError:
        raise MeshFormatError(
            f"the OBJ file is not valid {encoding.upper()} text (its byte-order mark or NUL "
            "bytes say it is); save it as UTF-8"
        ) from None
    return text.encode("utf-8")


def check_triangle_estimate(data: bytes, fmt: str, limits: Limits) -> None:
    """Refuse a file whose header / line count already exceeds the triangle limit (and,
    defensively, one whose header cannot be read: :class:`MeshFormatError`)."""
    from cleave.parsing import parse_input

    limits.check_triangles(parse_input(f"{fmt.upper()} file", estimate_triangles, data, fmt))
