"""The pattern file format (``.cpat``), version 1. See ``patterns/FORMAT.md``.

A :mod:`cleave_geometry.container` file with the magic ``b"CLVPAT\\r\\n"``, format
version 1, header format ``cleave.pattern`` and the arrays of :data:`ARRAYS`.

The pattern ID is ``pat_`` + the first 32 hex digits of the file's trailing SHA-256: the
same bytes always give the same ID, and a corrupted file fails its checksum.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cleave_geometry import VoronoiCells
from cleave_geometry.atomic import write_atomic
from cleave_geometry.container import ArraySpec, ContainerFormat, pack, unpack
from cleave_geometry.container import read_header as _read_header
from cleave_patterns.errors import PatternError, PatternFormatError
from cleave_patterns.pattern import Pattern, PatternSpec, bond_graph

MAGIC = b"CLVPAT\r\n"
FORMAT_VERSION = 1
FORMAT_NAME = "cleave.pattern"
MAX_HEADER = 1 << 20
MAX_FILE_BYTES = 1 << 30
ID_PREFIX = "pat_"
ID_HEX = 32

#: The arrays, in file order.
ARRAYS: tuple[ArraySpec, ...] = (
    ArraySpec("sites", "<f8", (3,)),
    ArraySpec("cell_vertex_offsets", "<i8"),
    ArraySpec("vertices", "<f8", (3,)),
    ArraySpec("cell_face_offsets", "<i8"),
    ArraySpec("face_vertex_offsets", "<i8"),
    ArraySpec("face_vertices", "<i4"),
    ArraySpec("face_neighbors", "<i4"),
    ArraySpec("face_normals", "<f8", (3,)),
    ArraySpec("face_offsets", "<f8"),
    ArraySpec("face_areas", "<f8"),
    ArraySpec("volumes", "<f8"),
    ArraySpec("centroids", "<f8", (3,)),
    ArraySpec("bond_pairs", "<i4", (2,)),
    ArraySpec("bond_areas", "<f8"),
)

CONTAINER = ContainerFormat(
    magic=MAGIC,
    version=FORMAT_VERSION,
    name=FORMAT_NAME,
    arrays=ARRAYS,
    max_header=MAX_HEADER,
    what="pattern",
    format_error=PatternFormatError,
    value_error=PatternError,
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
    }
    return pack(CONTAINER, header, values)


def read_header(data: bytes) -> dict[str, Any]:
    """Check magic, version and checksum of ``data`` and return its JSON header."""
    return _read_header(CONTAINER, data)


def from_bytes(data: bytes) -> Pattern:
    """Parse and validate a pattern file; raises :class:`PatternFormatError` on any defect."""
    header, views = unpack(CONTAINER, data)
    arrays: dict[str, NDArray[Any]] = {}
    for name, view in views.items():  # native byte order, owned, read-only
        arrays[name] = view.astype(view.dtype.str.replace("<", "="), copy=True)
        arrays[name].flags.writeable = False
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


def _validate(cells: VoronoiCells, spec: PatternSpec, arrays: dict[str, Any]) -> None:
    """Structural and geometric checks, so a loaded file never yields garbage cells."""
    n = cells.sites.shape[0]
    if n != spec.cells:
        raise PatternFormatError(f"pattern has {n} sites but its header says {spec.cells} cells")
    _check_layout(cells, n)
    _check_finite(arrays)
    face_cell = np.repeat(np.arange(n), np.diff(cells.cell_face_offsets))
    fv_face = np.repeat(np.arange(len(cells.face_neighbors)), np.diff(cells.face_vertex_offsets))
    _check_indices(cells, n, face_cell, fv_face)
    _check_volumes(cells, spec.region.volume)
    _check_planes(cells, face_cell, fv_face)
    _check_bonds(cells, arrays)


def _offsets_ok(off: NDArray[Any], total: int, count: int) -> bool:
    """True if ``off`` splits ``total`` items into ``count`` runs (from 0, non-decreasing)."""
    return (
        off.shape == (count + 1,)
        and off[0] == 0
        and off[-1] == total
        and bool(np.all(np.diff(off) >= 0))
    )


def _check_layout(cells: VoronoiCells, n: int) -> None:
    """The offset arrays, the lengths of the per-face and per-cell arrays, and the
    least vertices per face (3) and faces per cell (4)."""
    nf = len(cells.face_neighbors)
    if not _offsets_ok(cells.cell_vertex_offsets, len(cells.vertices), n):
        raise PatternFormatError("pattern cell_vertex_offsets are inconsistent")
    if not _offsets_ok(cells.cell_face_offsets, nf, n):
        raise PatternFormatError("pattern cell_face_offsets are inconsistent")
    if not _offsets_ok(cells.face_vertex_offsets, len(cells.face_vertices), nf):
        raise PatternFormatError("pattern face_vertex_offsets are inconsistent")
    per_face = [cells.face_normals, cells.face_offsets, cells.face_areas]
    if any(len(a) != nf for a in per_face) or len(cells.volumes) != n or len(cells.centroids) != n:
        raise PatternFormatError("pattern per-face or per-cell arrays have mismatched lengths")
    if np.any(np.diff(cells.face_vertex_offsets) < 3) or np.any(
        np.diff(cells.cell_face_offsets) < 4
    ):
        raise PatternFormatError("pattern has a face with < 3 vertices or a cell with < 4 faces")


def _check_finite(arrays: dict[str, Any]) -> None:
    """The floating-point arrays have finite values only."""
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


def _check_indices(
    cells: VoronoiCells, n: int, face_cell: NDArray[Any], fv_face: NDArray[Any]
) -> None:
    """Face vertices index their cell's vertices; face neighbours are cells or < 0."""
    nverts = np.diff(cells.cell_vertex_offsets)[face_cell[fv_face]]
    if np.any(cells.face_vertices < 0) or np.any(cells.face_vertices >= nverts):
        raise PatternFormatError("pattern face vertex index out of range")
    if np.any(cells.face_neighbors < -1) or np.any(cells.face_neighbors >= n):
        raise PatternFormatError("pattern face neighbour index out of range")


def _check_volumes(cells: VoronoiCells, region_volume: float) -> None:
    """Every cell has a positive volume and together they fill the region."""
    if np.any(cells.volumes <= 0):
        raise PatternFormatError("pattern has a cell with non-positive volume")
    if abs(float(np.sum(cells.volumes)) - region_volume) > 1e-9 * region_volume:
        raise PatternFormatError("pattern cell volumes do not add up to the region volume")


def _check_planes(cells: VoronoiCells, face_cell: NDArray[Any], fv_face: NDArray[Any]) -> None:
    """Every face vertex lies on its face's plane."""
    gv = cells.face_vertices.astype(np.int64) + cells.cell_vertex_offsets[face_cell[fv_face]]
    dist = np.einsum("ij,ij->i", cells.vertices[gv], cells.face_normals[fv_face])
    if np.any(np.abs(dist - cells.face_offsets[fv_face]) > 1e-7):
        raise PatternFormatError("pattern face vertices do not lie on their planes")


def _check_bonds(cells: VoronoiCells, arrays: dict[str, Any]) -> None:
    """The stored bond graph is the one the cells give."""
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
