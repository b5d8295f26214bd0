"""The pattern file format (``.cpat``), version 1. See ``patterns/FORMAT.md``.

Layout, all integers little-endian::

    0   8 bytes   magic  b"CLVPAT\\r\\n"
    8   u32       format version (1)
    12  u32       header length H
    16  H bytes   header: canonical JSON (UTF-8, sorted keys, no spaces)
    ..  padding   zero bytes up to a multiple of 8
    ..  arrays    each at header["arrays"][k]["offset"] (from the start of the data
                  block, 8-byte aligned), C order, little-endian
    end 32 bytes  SHA-256 of every byte before it

The pattern ID is ``pat_`` + the first 32 hex digits of that SHA-256: the same bytes
always give the same ID, and a corrupted file fails its checksum.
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

from cleave_geometry import VoronoiCells
from cleave_patterns.errors import PatternError, PatternFormatError
from cleave_patterns.pattern import Pattern, PatternSpec, bond_graph

MAGIC = b"CLVPAT\r\n"
FORMAT_VERSION = 1
FORMAT_NAME = "cleave.pattern"
MAX_HEADER = 1 << 20
MAX_FILE_BYTES = 1 << 30
ID_PREFIX = "pat_"
ID_HEX = 32

_FIXED = struct.Struct("<8sII")

#: (name, dtype, columns) in file order; columns 0 means 1-D.
ARRAYS: tuple[tuple[str, str, int], ...] = (
    ("sites", "<f8", 3),
    ("cell_vertex_offsets", "<i8", 0),
    ("vertices", "<f8", 3),
    ("cell_face_offsets", "<i8", 0),
    ("face_vertex_offsets", "<i8", 0),
    ("face_vertices", "<i4", 0),
    ("face_neighbors", "<i4", 0),
    ("face_normals", "<f8", 3),
    ("face_offsets", "<f8", 0),
    ("face_areas", "<f8", 0),
    ("volumes", "<f8", 0),
    ("centroids", "<f8", 3),
    ("bond_pairs", "<i4", 2),
    ("bond_areas", "<f8", 0),
)


def pattern_id(data: bytes) -> str:
    """The ID of a pattern file's bytes (taken from its trailing checksum)."""
    if len(data) < 32:
        raise PatternFormatError("not a pattern file: too short")
    return ID_PREFIX + data[-32:].hex()[:ID_HEX]


def is_pattern_id(value: str) -> bool:
    """True if ``value`` has the shape of a pattern ID."""
    hexpart = value[len(ID_PREFIX) :]
    return (
        value.startswith(ID_PREFIX)
        and len(hexpart) == ID_HEX
        and all(c in "0123456789abcdef" for c in hexpart)
    )


def to_bytes(pattern: Pattern) -> bytes:
    """Serialise ``pattern`` canonically: equal patterns give identical bytes."""
    c = pattern.cells
    pairs, areas = pattern.bonds
    values: dict[str, NDArray[Any]] = {
        "sites": c.sites,
        "cell_vertex_offsets": c.cell_vertex_offsets,
        "vertices": c.vertices,
        "cell_face_offsets": c.cell_face_offsets,
        "face_vertex_offsets": c.face_vertex_offsets,
        "face_vertices": c.face_vertices,
        "face_neighbors": np.maximum(c.face_neighbors, -1),
        "face_normals": c.face_normals,
        "face_offsets": c.face_offsets,
        "face_areas": c.face_areas,
        "volumes": c.volumes,
        "centroids": c.centroids,
        "bond_pairs": pairs,
        "bond_areas": areas,
    }
    blobs = []
    table = []
    offset = 0
    for name, dtype, _cols in ARRAYS:
        arr = np.ascontiguousarray(values[name], dtype=dtype)
        raw = arr.tobytes()
        table.append({"name": name, "dtype": dtype, "shape": list(arr.shape), "offset": offset})
        blobs.append(raw + b"\0" * (-len(raw) % 8))
        offset += len(blobs[-1])
    header = {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "generator": {"name": "cleave_patterns", "version": pattern.generator_version},
        **pattern.spec.to_json(),
        "cell_count": pattern.count,
        "face_count": len(c.face_areas),
        "bond_count": len(areas),
        "volume_total": pattern.volume_total,
        "region_volume": pattern.spec.region.volume,
        "arrays": table,
    }
    hjson = _canonical_json(header)
    head = _FIXED.pack(MAGIC, FORMAT_VERSION, len(hjson)) + hjson
    head += b"\0" * (-len(head) % 8)
    body = head + b"".join(blobs)
    return body + hashlib.sha256(body).digest()


def _canonical_json(obj: Any) -> bytes:
    try:
        text = json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)
    except ValueError as exc:
        raise PatternError(f"pattern metadata is not finite JSON: {exc}") from exc
    return text.encode("ascii")


def read_header(data: bytes) -> dict[str, Any]:
    """Check magic, version and checksum of ``data`` and return its JSON header."""
    if len(data) < _FIXED.size + 32:
        raise PatternFormatError("not a pattern file: too short")
    magic, version, hlen = _FIXED.unpack_from(data, 0)
    if magic != MAGIC:
        raise PatternFormatError("not a Cleave pattern file (bad magic bytes)")
    if version != FORMAT_VERSION:
        raise PatternFormatError(
            f"pattern format version {version} is not supported (this build reads {FORMAT_VERSION})"
        )
    if hlen > MAX_HEADER or _FIXED.size + hlen + 32 > len(data):
        raise PatternFormatError("pattern file is truncated (header runs past the end)")
    body = data[:-32]
    if hashlib.sha256(body).digest() != data[-32:]:
        raise PatternFormatError("pattern file is corrupted or truncated (checksum mismatch)")
    try:
        header = json.loads(data[_FIXED.size : _FIXED.size + hlen].decode("ascii"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise PatternFormatError(f"pattern header is not valid JSON: {exc}") from exc
    if not isinstance(header, dict) or header.get("format") != FORMAT_NAME:
        raise PatternFormatError("pattern header does not describe a cleave.pattern")
    return header


def from_bytes(data: bytes) -> Pattern:
    """Parse and validate a pattern file; raises :class:`PatternFormatError` on any defect."""
    header = read_header(data)
    hlen = _FIXED.unpack_from(data, 0)[2]
    start = _FIXED.size + hlen
    start += -start % 8
    end = len(data) - 32
    arrays = _read_arrays(data, header, start, end)
    try:
        spec = PatternSpec.from_json(header)
    except PatternError as exc:
        raise PatternFormatError(f"pattern header has an invalid spec: {exc}") from exc
    gen = header.get("generator")
    if not isinstance(gen, dict) or not isinstance(gen.get("version"), int):
        raise PatternFormatError("pattern header lacks the generator version")
    cells = VoronoiCells(
        sites=arrays["sites"],
        cell_vertex_offsets=arrays["cell_vertex_offsets"],
        vertices=arrays["vertices"],
        cell_face_offsets=arrays["cell_face_offsets"],
        face_vertex_offsets=arrays["face_vertex_offsets"],
        face_vertices=arrays["face_vertices"],
        face_neighbors=arrays["face_neighbors"],
        face_normals=arrays["face_normals"],
        face_offsets=arrays["face_offsets"],
        face_areas=arrays["face_areas"],
        volumes=arrays["volumes"],
        centroids=arrays["centroids"],
    )
    _validate(cells, spec, arrays)
    pattern = Pattern(spec=spec, cells=cells, generator_version=int(gen["version"]))
    pattern.__dict__["id"] = pattern_id(data)  # seed the cached ID from the bytes read
    return pattern


def _read_arrays(data: bytes, header: dict[str, Any], start: int, end: int) -> dict[str, Any]:
    table = header.get("arrays")
    if not isinstance(table, list) or len(table) != len(ARRAYS):
        raise PatternFormatError("pattern header has a bad array table")
    out: dict[str, Any] = {}
    for entry, (name, dtype, cols) in zip(table, ARRAYS, strict=True):
        if not isinstance(entry, dict) or entry.get("name") != name or entry.get("dtype") != dtype:
            raise PatternFormatError(f"pattern array table: expected {name!r} ({dtype})")
        shape = entry.get("shape")
        offset = entry.get("offset")
        ok_shape = (
            isinstance(shape, list)
            and len(shape) == (2 if cols else 1)
            and all(isinstance(s, int) and s >= 0 for s in shape)
            and (not cols or shape[1] == cols)
        )
        if not ok_shape or not isinstance(offset, int) or offset < 0 or offset % 8:
            raise PatternFormatError(f"pattern array {name!r} has a bad shape or offset")
        count = int(np.prod(shape))  # type: ignore[arg-type]
        nbytes = count * np.dtype(dtype).itemsize
        if start + offset + nbytes > end:
            raise PatternFormatError(f"pattern array {name!r} runs past the end of the file")
        arr = np.frombuffer(data, dtype=dtype, count=count, offset=start + offset).reshape(shape)
        out[name] = arr.astype(dtype.replace("<", "="), copy=True)
        out[name].flags.writeable = False
    return out


def _validate(cells: VoronoiCells, spec: PatternSpec, arrays: dict[str, Any]) -> None:
    """Structural and geometric checks, so a loaded file never yields garbage cells."""
    n = cells.sites.shape[0]
    if n != spec.cells:
        raise PatternFormatError(f"pattern has {n} sites but its header says {spec.cells} cells")

    def offsets_ok(off: NDArray[Any], total: int, count: int) -> bool:
        return (
            off.shape == (count + 1,)
            and off[0] == 0
            and off[-1] == total
            and bool(np.all(np.diff(off) >= 0))
        )

    nf = len(cells.face_neighbors)
    if not offsets_ok(cells.cell_vertex_offsets, len(cells.vertices), n):
        raise PatternFormatError("pattern cell_vertex_offsets are inconsistent")
    if not offsets_ok(cells.cell_face_offsets, nf, n):
        raise PatternFormatError("pattern cell_face_offsets are inconsistent")
    if not offsets_ok(cells.face_vertex_offsets, len(cells.face_vertices), nf):
        raise PatternFormatError("pattern face_vertex_offsets are inconsistent")
    per_face = [cells.face_normals, cells.face_offsets, cells.face_areas]
    if any(len(a) != nf for a in per_face) or len(cells.volumes) != n or len(cells.centroids) != n:
        raise PatternFormatError("pattern per-face or per-cell arrays have mismatched lengths")
    if np.any(np.diff(cells.face_vertex_offsets) < 3) or np.any(
        np.diff(cells.cell_face_offsets) < 4
    ):
        raise PatternFormatError("pattern has a face with < 3 vertices or a cell with < 4 faces")
    for name in (
        "sites",
        "vertices",
        "face_normals",
        "face_offsets",
        "face_areas",
        "volumes",
        "centroids",
        "bond_areas",
    ):
        if not np.all(np.isfinite(arrays[name])):
            raise PatternFormatError(f"pattern array {name!r} has non-finite values")
    face_cell = np.repeat(np.arange(n), np.diff(cells.cell_face_offsets))
    fv_face = np.repeat(np.arange(nf), np.diff(cells.face_vertex_offsets))
    nverts = np.diff(cells.cell_vertex_offsets)[face_cell[fv_face]]
    if np.any(cells.face_vertices < 0) or np.any(cells.face_vertices >= nverts):
        raise PatternFormatError("pattern face vertex index out of range")
    if np.any(cells.face_neighbors < -1) or np.any(cells.face_neighbors >= n):
        raise PatternFormatError("pattern face neighbour index out of range")
    if np.any(cells.volumes <= 0):
        raise PatternFormatError("pattern has a cell with non-positive volume")
    region_volume = spec.region.volume
    if abs(float(np.sum(cells.volumes)) - region_volume) > 1e-9 * region_volume:
        raise PatternFormatError("pattern cell volumes do not add up to the region volume")
    # Every face vertex lies on its face's plane.
    gv = cells.face_vertices.astype(np.int64) + cells.cell_vertex_offsets[face_cell[fv_face]]
    dist = np.einsum("ij,ij->i", cells.vertices[gv], cells.face_normals[fv_face])
    if np.any(np.abs(dist - cells.face_offsets[fv_face]) > 1e-7):
        raise PatternFormatError("pattern face vertices do not lie on their planes")
    pairs, areas = bond_graph(cells)
    if not (
        np.array_equal(pairs, arrays["bond_pairs"])
        and np.allclose(areas, arrays["bond_areas"], rtol=0, atol=1e-12)
    ):
        raise PatternFormatError("pattern bond graph does not match its cells")


def save(pattern: Pattern, path: str | os.PathLike[str]) -> str:
    """Write ``pattern`` to ``path`` atomically (temp file + rename); returns its ID."""
    data = to_bytes(pattern)
    write_atomic(Path(path), data)
    return pattern_id(data)


def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder and a rename."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load(path: str | os.PathLike[str]) -> Pattern:
    """Read and validate a pattern file."""
    p = Path(path)
    try:
        size = p.stat().st_size
        if size > MAX_FILE_BYTES:
            raise PatternFormatError(f"{p}: pattern file too large ({size} bytes)")
        data = p.read_bytes()
    except IsADirectoryError:
        raise PatternFormatError(f"{p}: is a directory, not a pattern file") from None
    except FileNotFoundError:
        raise PatternFormatError(f"{p}: no such file") from None
    except PermissionError:
        raise PatternFormatError(f"{p}: permission denied") from None
    except PatternFormatError:
        raise
    except OSError as exc:
        raise PatternFormatError(f"{p}: cannot read ({exc.strerror or exc})") from None
    try:
        return from_bytes(data)
    except PatternFormatError as exc:
        raise PatternFormatError(f"{p}: {exc}") from None
