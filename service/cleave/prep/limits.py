"""Size limits, checked before any heavy work (parsing, repair, decomposition)."""

from __future__ import annotations

import json
import re
import struct
from dataclasses import dataclass

from cleave.errors import MeshFormatError, MeshLimitError

DEFAULT_MAX_FILE_BYTES = 64 * 1024 * 1024
DEFAULT_MAX_TRIANGLES = 1_000_000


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


_PLY_FACE = re.compile(rb"^element\s+face\s+(\d+)\s*$", re.MULTILINE)
_MAX_HEADER = 1 << 16


def estimate_triangles(data: bytes, fmt: str) -> int:
    """A cheap upper-bound-ish triangle count read from headers or line counts.

    OBJ: polygon lines (each at least one triangle); STL: the binary header count or the
    ``facet`` keywords; PLY: the ``element face`` count; glTF/GLB: index accessor counts / 3.
    Raises :class:`MeshFormatError` for a header that is implausible for the file size.
    """
    if fmt == "obj":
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
    if fmt == "glb":
        if len(data) < 20:
            raise MeshFormatError(f"truncated GLB: {len(data)} bytes, header needs 20")
        _magic, _version, length, chunk_len, _chunk_type = struct.unpack_from("<4sIIII", data, 0)
        if length > len(data) or 20 + chunk_len > len(data):
            raise MeshFormatError(
                f"truncated GLB: header declares {max(length, 20 + chunk_len)} bytes "
                f"but the file has {len(data)}"
            )
        raw = data[20 : 20 + chunk_len]
    else:
        raw = data
    try:
        doc = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise MeshFormatError(f"malformed glTF JSON: {' '.join(str(exc).split())[:120]}") from exc
    if not isinstance(doc, dict):
        raise MeshFormatError("malformed glTF JSON: the document is not an object")
    accessors = doc.get("accessors") or []
    total = 0
    for mesh in doc.get("meshes") or []:
        for prim in (mesh or {}).get("primitives") or []:
            index = (prim or {}).get("indices")
            if isinstance(index, int) and 0 <= index < len(accessors):
                count = (accessors[index] or {}).get("count", 0)
                total += int(count) // 3 if isinstance(count, int) else 0
    return total


def check_triangle_estimate(data: bytes, fmt: str, limits: Limits) -> None:
    """Refuse a file whose header / line count already exceeds the triangle limit."""
    limits.check_triangles(estimate_triangles(data, fmt))
