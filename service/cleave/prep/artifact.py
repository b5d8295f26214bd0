"""The prepared-mesh artifact (``.cmesh``), version 2. See ``service/cleave/prep/FORMAT.md``.

A :mod:`cleave_geometry.container` file with the magic ``b"CLVMESH\\n"``, format
version 2, header format ``cleave.prepared_mesh`` and the arrays of :data:`ARRAYS`.

The mesh ID (``mesh_`` + 32 hex digits) is a hash of the source file's SHA-256, the
canonical preparation parameters and the format version, stored in the header.
Version 2 adds the materials (header ``materials``) and their texture images (arrays
``image_offsets`` and ``image_data``: each image's original file bytes).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cleave.errors import MeshFormatError
from cleave.prep.accel import TriangleGrid
from cleave.prep.materials import MaterialSet
from cleave.prep.model import ConvexPiece, PreparedMesh, SurfaceMesh
from cleave_geometry.atomic import write_atomic
from cleave_geometry.canonical import content_id
from cleave_geometry.container import ArraySpec, ContainerFormat, pack, unpack
from cleave_geometry.container import read_header as _read_header

MAGIC = b"CLVMESH\n"
FORMAT_VERSION = 2
FORMAT_NAME = "cleave.prepared_mesh"
ID_PREFIX = "mesh_"
ID_HEX = 32
MAX_HEADER = 16 << 20

#: The arrays, in file order.
ARRAYS: tuple[ArraySpec, ...] = (
    ArraySpec("positions", "<f8", (3,)),
    ArraySpec("triangles", "<i4", (3,)),
    ArraySpec("corner_uvs", "<f4", (3, 2)),
    ArraySpec("corner_normals", "<f4", (3, 3)),
    ArraySpec("materials", "<i4"),
    ArraySpec("generated", "|u1"),
    ArraySpec("hull_vertex_offsets", "<i8"),
    ArraySpec("hull_vertices", "<f8", (3,)),
    ArraySpec("hull_triangle_offsets", "<i8"),
    ArraySpec("hull_triangles", "<i4", (3,)),
    ArraySpec("grid_origin", "<f8"),
    ArraySpec("grid_cell", "<f8"),
    ArraySpec("grid_dims", "<i8"),
    ArraySpec("grid_starts", "<i8"),
    ArraySpec("grid_items", "<i4"),
    ArraySpec("image_offsets", "<i8"),
    ArraySpec("image_data", "|u1"),
)

CONTAINER = ContainerFormat(
    magic=MAGIC,
    version=FORMAT_VERSION,
    name=FORMAT_NAME,
    arrays=ARRAYS,
    max_header=MAX_HEADER,
    what="prepared-mesh",
    format_error=MeshFormatError,
    value_error=MeshFormatError,
    version_hint="; prepare the mesh again",
)


def mesh_id(source_sha256: str, params: dict[str, Any]) -> str:
    """The prepared-mesh ID for a source hash and preparation parameters."""
    key = {"format_version": FORMAT_VERSION, "params": params, "source": source_sha256}
    try:
        return content_id(ID_PREFIX, key, ID_HEX)
    except ValueError as exc:
        raise MeshFormatError(f"prepared-mesh metadata is not finite JSON: {exc}") from exc


def to_bytes(prepared: PreparedMesh) -> bytes:
    """Serialise ``prepared`` canonically (timings — ``seconds``, ``timings`` — are not stored)."""
    s = prepared.surface
    values: dict[str, NDArray[Any]] = {
        **_surface_arrays(s),
        **_hull_arrays(prepared.hulls),
        **_grid_arrays(prepared.grid),
        **_image_arrays(s),
    }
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
    }
    return pack(CONTAINER, header, values)


def _surface_arrays(s: SurfaceMesh) -> dict[str, NDArray[Any]]:
    """The surface's arrays (corner UVs empty when it has none)."""
    return {
        "positions": s.positions,
        "triangles": s.triangles,
        "corner_uvs": s.corner_uvs if s.corner_uvs is not None else np.zeros((0, 3, 2)),
        "corner_normals": s.corner_normals,
        "materials": s.materials,
        "generated": s.generated.astype(np.uint8),
    }


def _hull_arrays(hulls: tuple[ConvexPiece, ...]) -> dict[str, NDArray[Any]]:
    """The hulls' vertices and triangles, each concatenated, with their offsets."""
    hv = [h.vertices for h in hulls]
    ht = [h.triangles for h in hulls]
    return {
        "hull_vertex_offsets": np.cumsum([0] + [len(v) for v in hv]),
        "hull_vertices": np.concatenate(hv) if hv else np.zeros((0, 3)),
        "hull_triangle_offsets": np.cumsum([0] + [len(t) for t in ht]),
        "hull_triangles": np.concatenate(ht) if ht else np.zeros((0, 3)),
    }


def _grid_arrays(grid: TriangleGrid | None) -> dict[str, NDArray[Any]]:
    """The triangle grid's arrays (all empty without a grid)."""
    return {
        "grid_origin": grid.origin if grid else np.zeros(0),
        "grid_cell": grid.cell if grid else np.zeros(0),
        "grid_dims": grid.dims if grid else np.zeros(0),
        "grid_starts": grid.starts if grid else np.zeros(0),
        "grid_items": grid.items if grid else np.zeros(0),
    }


def _image_arrays(s: SurfaceMesh) -> dict[str, NDArray[Any]]:
    """The texture images' file bytes, concatenated, with their offsets."""
    images = [] if s.material_set is None else [i.data for i in s.material_set.images()]
    return {
        "image_offsets": np.cumsum([0] + [len(d) for d in images]),
        "image_data": np.frombuffer(b"".join(images), dtype=np.uint8),
    }


def is_artifact(data: bytes) -> bool:
    """True if ``data`` starts with the prepared-mesh magic bytes."""
    return data[:8] == MAGIC


def read_header(data: bytes) -> dict[str, Any]:
    """Check magic, version and checksum and return the JSON header."""
    return _read_header(CONTAINER, data)


def from_bytes(data: bytes) -> PreparedMesh:
    """Parse a prepared-mesh file (arrays are read-only views of ``data``)."""
    header, a = unpack(CONTAINER, data)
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


def write_artifact(prepared: PreparedMesh, path: str | os.PathLike[str]) -> Path:
    """Write ``prepared`` atomically (temporary file in the same folder, then rename)."""
    return write_atomic(path, to_bytes(prepared), mode=0o644)


def read_artifact(path: str | os.PathLike[str]) -> PreparedMesh:
    """Load a prepared-mesh file."""
    return from_bytes(Path(path).read_bytes())
