"""Import OBJ, glTF/GLB, STL and PLY into one indexed triangle mesh with render attributes.

Every submesh / primitive / material of the file becomes part of one object: triangles
keep a material index (one per distinct material or submesh name), per-corner UVs and
per-corner normals. Vertices are then welded by exact position, so UV and normal seams
no longer split the topology while the corner attributes keep the seams.

Materials keep their description (:mod:`cleave.prep.material_import`): a GLB carries its
images; an OBJ's MTL and images, or a text glTF's buffers and images, are read through
``resources`` (the folder beside the file) or come in a ``.zip`` upload with the mesh.
"""

from __future__ import annotations

import io
import json
import logging
import re
import struct
import threading
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cleave.errors import MeshError, MeshFormatError
from cleave.parsing import parse_input, scrub
from cleave.prep.limits import (
    Limits,
    check_coordinates,
    check_triangle_estimate,
    obj_as_utf8,
)
from cleave.prep.material_import import Catalogue, gltf_catalogue, obj_catalogue, split_gltf
from cleave.prep.materials import INTERIOR_NAME, MaterialSet
from cleave.prep.resources import Resources, open_bundle
from cleave.prep.topology import vertex_components

#: Canonical format names and the file extensions / media types that select them.
FORMATS: dict[str, str] = {
    "obj": "obj",
    "stl": "stl",
    "ply": "ply",
    "glb": "glb",
    "gltf": "gltf",
    "zip": "zip",
}
MEDIA_TYPES: dict[str, str] = {
    "model/obj": "obj",
    "text/plain+obj": "obj",
    "model/stl": "stl",
    "model/x.stl-binary": "stl",
    "model/x.stl-ascii": "stl",
    "application/sla": "stl",
    "application/vnd.ms-pki.stl": "stl",
    "model/ply": "ply",
    "application/ply": "ply",
    "model/gltf-binary": "glb",
    "model/gltf+json": "gltf",
    "application/zip": "zip",
    "application/x-zip-compressed": "zip",
}


@dataclass(frozen=True, eq=False)
class RawMesh:
    """An imported mesh, welded by position, before any repair.

    ``positions`` (V, 3) float64 are unique; ``triangles`` (T, 3) int64 index them;
    ``corner_uvs`` (T, 3, 2) or ``None``; ``corner_normals`` (T, 3, 3); ``materials``
    (T,) index ``material_names``; ``file_vertices`` counts vertices before welding and
    ``file_parts`` the parts connected through vertices equal in position, UV and normal
    (what tools that keep attribute seams, like trimesh, call bodies).
    ``material_set`` describes the materials (aligned with ``material_names``);
    ``material_notes`` says what of them could not be kept; ``resources`` lists the
    companion files read from beside the file, ``(name, SHA-256)`` sorted by name.
    """

    positions: NDArray[np.float64]
    triangles: NDArray[np.int64]
    corner_uvs: NDArray[np.float32] | None
    corner_normals: NDArray[np.float32]
    materials: NDArray[np.int32]
    material_names: tuple[str, ...]
    file_vertices: int
    file_parts: int
    format: str
    material_set: MaterialSet | None = None
    material_notes: tuple[str, ...] = ()
    resources: tuple[tuple[str, str], ...] = ()


def detect_format(data: bytes, name: str | None = None) -> str:
    """The mesh format of ``data`` from a filename / extension / media type, else sniffed."""
    if name:
        key = name.strip().lower()
        if key in MEDIA_TYPES:
            return MEDIA_TYPES[key]
        ext = key.rsplit(".", 1)[-1] if "." in key else key
        if ext in FORMATS:
            return FORMATS[ext]
        if "/" not in key and "." in key:
            raise MeshFormatError(
                f"unsupported mesh format '.{ext}' (supported: OBJ, glTF, GLB, STL, PLY)"
            )
        if "/" in key and key not in ("application/octet-stream", "text/plain"):
            raise MeshFormatError(
                f"unsupported media type '{key}' (supported: OBJ, glTF, GLB, STL, PLY)"
            )
    return sniff_format(data)


def sniff_format(data: bytes) -> str:
    """Guess the format from the first bytes; raises :class:`MeshFormatError` if unknown."""
    head = data[:512]
    if head.startswith(b"glTF"):
        return "glb"
    if head.startswith(b"PK\x03\x04"):
        return "zip"
    if head.startswith(b"ply"):
        return "ply"
    stripped = head.lstrip()
    if stripped.startswith(b"{"):
        return "gltf"
    if stripped[:5].lower() == b"solid" and b"facet" in data[:4096]:
        return "stl"
    if len(data) >= 84:
        (count,) = struct.unpack_from("<I", data, 80)
        if 84 + 50 * count == len(data):
            return "stl"
    window = data[:65536]
    if len(data) > len(window):
        cut = window.rfind(b"\n") + 1
        if b"\x00" in window[:4096]:  # UTF-16 text: whole code units
            cut += cut % 2
        window = window[:cut]
    try:
        text = obj_as_utf8(window).decode("utf-8")  # OBJ in UTF-16 or Latin-1 too
    except (MeshFormatError, UnicodeDecodeError):
        text = ""
    lines = [ln.strip() for ln in text.splitlines()]
    if any(ln.startswith(("v ", "f ", "vt ", "vn ", "o ", "g ", "mtllib ")) for ln in lines):
        return "obj"
    raise MeshFormatError("unrecognised mesh data (expected OBJ, glTF, GLB, STL or PLY)")


def load_mesh(
    data: bytes,
    name: str | None = None,
    limits: Limits | None = None,
    resources: Resources | None = None,
) -> RawMesh:
    """Parse mesh file bytes into one welded :class:`RawMesh`.

    ``name`` is a filename, an extension or a media type (sniffed when absent); a ``.zip``
    holds one mesh file and its companion files. ``resources`` are the files beside the
    mesh (an OBJ's MTL and images, a glTF's buffers and images). Raises
    :class:`MeshFormatError` for unreadable or malformed data and
    :class:`~cleave.errors.MeshLimitError` when over ``limits`` (checked before parsing).
    """
    limits = Limits() if limits is None else limits
    limits.check_file_size(len(data))
    if len(data) == 0:
        raise MeshFormatError("the mesh file is empty (0 bytes)")
    # Whatever a parser raises on bad bytes is reported as a malformed file (422).
    return parse_input("mesh file", _load_mesh, data, name, limits, resources)


def _load_mesh(
    data: bytes, name: str | None, limits: Limits, resources: Resources | None
) -> RawMesh:
    fmt = detect_format(data, name)
    outside = resources
    if fmt == "zip":
        bundle = open_bundle(data, limits)
        data, resources, outside = bundle.data, bundle.resources, None
        fmt = detect_format(data, bundle.name)
        if fmt == "zip":
            raise MeshFormatError("a .zip upload must hold a mesh file, not another .zip")
    if fmt == "obj":
        data = obj_as_utf8(data)
    check_triangle_estimate(data, fmt, limits)
    if fmt == "gltf" and resources is None:
        _check_gltf_buffers(data)
    scene, catalogue = _parse(data, fmt, resources)
    parts = _collect(scene)
    if not parts:
        raise MeshFormatError(f"the {fmt.upper()} file contains no triangles")
    mesh = _merge(parts, fmt, limits, catalogue)
    used = () if outside is None else tuple(sorted(outside.read_files.items()))
    return replace(mesh, resources=used)


def _parse(data: bytes, fmt: str, resources: Resources | None) -> tuple[Any, Catalogue]:
    import trimesh

    resolver = None
    catalogue = Catalogue()
    if fmt == "obj":
        catalogue = obj_catalogue(_mtllibs(data), _usemtl(data), resources)
        data, resolver = _obj_materials(data)
    elif fmt in ("glb", "gltf"):
        src = split_gltf(data, fmt, resources)
        catalogue = gltf_catalogue(src, resources)
        data = src.for_trimesh(fmt)
        resolver = _resolver(src.buffers) if src.buffers else None
    return _load_scene(trimesh, data, fmt, resolver), catalogue


def _load_scene(trimesh: Any, data: bytes, fmt: str, resolver: Any) -> Any:
    try:
        with warnings.catch_warnings(), _quiet_trimesh():
            warnings.simplefilter("ignore")
            return trimesh.load(
                file_obj=io.BytesIO(data),
                file_type=fmt,
                process=False,
                force="scene",
                resolver=resolver,
            )
    except MeshError:
        raise
    except IndexError as exc:
        raise MeshFormatError(
            f"malformed {fmt.upper()} file: a face references a vertex that does not exist "
            f"({_short(exc)})"
        ) from exc
    except MemoryError as exc:
        raise MeshFormatError(
            f"malformed {fmt.upper()} file: it declares more data than fits"
        ) from exc
    except Exception as exc:  # trimesh raises many kinds (ValueError, KeyError, …) on bad input
        raise MeshFormatError(f"malformed {fmt.upper()} file: {_short(exc)}") from exc


_USEMTL = re.compile(rb"^[ \t]*usemtl[ \t]+([^\r\n]+?)[ \t]*\r?$", re.MULTILINE)
_MTLLIB = re.compile(rb"^[ \t]*mtllib[^\r\n]*$", re.MULTILINE)
_MTLLIB_NAMES = re.compile(rb"^[ \t]*mtllib[ \t]+([^\r\n]+?)[ \t]*\r?$", re.MULTILINE)
_MTL_NAME = "__cleave_materials.mtl"


def _usemtl(data: bytes) -> list[str]:
    """The OBJ's ``usemtl`` names, in order of first use."""
    names = dict.fromkeys(m.strip() for m in _USEMTL.findall(data))
    return [n.decode("utf-8", "replace") for n in names]


def _mtllibs(data: bytes) -> list[str]:
    """The material library files the OBJ's ``mtllib`` statements name (a statement may
    name several, separated by spaces; a name with spaces is kept whole when it ends in
    ``.mtl`` only once)."""
    out: list[str] = []
    for m in _MTLLIB_NAMES.findall(data):
        text = m.decode("utf-8", "replace").strip()
        names = [text] if text.lower().count(".mtl") <= 1 else text.split()
        out.extend(n for n in names if n not in out)
    return out


def _obj_materials(data: bytes) -> tuple[bytes, Any]:
    """Keep OBJ ``usemtl`` groups as materials although the .mtl file is not uploaded.

    The file's own ``mtllib`` lines (unresolvable: there is no folder) are replaced by a
    generated library declaring every ``usemtl`` name, so trimesh splits by material.
    """
    names = list(dict.fromkeys(m.strip() for m in _USEMTL.findall(data)))
    if not names:
        return data, None
    library = b"".join(b"newmtl " + n + b"\nKd 0.8 0.8 0.8\n" for n in names)
    text = b"mtllib " + _MTL_NAME.encode() + b"\n" + _MTLLIB.sub(b"", data)
    return text, _resolver({_MTL_NAME: library})


def _resolver(files: dict[str, bytes]) -> Any:
    """A trimesh resolver serving ``files`` (name → bytes) and nothing else."""
    from trimesh.resolvers import Resolver

    class _Files(Resolver):
        def __init__(self) -> None:
            pass

        def get(self, name: str) -> bytes:
            return files[name]

        def keys(self) -> list[str]:
            return list(files)

        def write(self, name: str, data: bytes) -> None:
            raise NotImplementedError

        def namespaced(self, namespace: str) -> Any:
            return self

    return _Files()


def _check_gltf_buffers(data: bytes) -> None:
    """A text glTF must embed its buffers (data URIs): there is no folder to resolve from."""
    try:
        doc = json.loads(data)
    except (UnicodeDecodeError, ValueError) as exc:
        raise MeshFormatError(f"malformed glTF JSON: {_short(exc)}") from exc
    except RecursionError:
        raise MeshFormatError("malformed glTF JSON: it is nested too deeply") from None
    buffers = doc.get("buffers") if isinstance(doc, dict) else None
    for buf in buffers if isinstance(buffers, list) else []:
        uri = buf.get("uri") if isinstance(buf, dict) else None
        if isinstance(uri, str) and not uri.startswith("data:"):
            raise MeshFormatError(
                f"glTF references the external file '{uri[:80]}': upload a GLB, a .zip "
                "with the glTF and its files, or embed the buffers as data URIs"
            )


class _QuietFilter(logging.Filter):
    """Drops trimesh's log records (warnings with tracebacks) raised while we parse."""

    local = threading.local()

    def filter(self, record: logging.LogRecord) -> bool:
        return not getattr(self.local, "active", False)


_FILTER = _QuietFilter()


@contextmanager
def _quiet_trimesh() -> Iterator[None]:
    for name in list(logging.Logger.manager.loggerDict):
        if name == "trimesh" or name.startswith("trimesh."):
            logger = logging.getLogger(name)
            if _FILTER not in logger.filters:
                logger.addFilter(_FILTER)
    _FILTER.local.active = True
    try:
        yield
    finally:
        _FILTER.local.active = False


def _short(exc: BaseException) -> str:
    text = scrub(str(exc)) or type(exc).__name__  # a parser's message, without paths
    return text[:160]


@dataclass
class _Part:
    name: str
    vertices: NDArray[np.float64]
    faces: NDArray[np.int64]
    uv: NDArray[np.float64] | None
    normals: NDArray[np.float64] | None


def _collect(scene: Any) -> list[_Part]:
    """Every triangle geometry of the scene, transformed to world space, ordered by
    geometry name and transform (trimesh names some nodes at random: not their order)."""
    import trimesh

    parts: list[_Part] = []
    graph = scene.graph
    placed = [graph[node] for node in graph.nodes_geometry]
    placed.sort(key=lambda tg: (str(tg[1]), np.asarray(tg[0], dtype=np.float64).tobytes()))
    for transform, geom_name in placed:
        geom = scene.geometry.get(geom_name)
        if not isinstance(geom, trimesh.Trimesh):
            continue
        vertices = np.asarray(geom.vertices, dtype=np.float64)
        faces = np.asarray(geom.faces, dtype=np.int64)
        if faces.size == 0:
            continue
        _check_geometry(vertices, faces)
        uv = _uv_of(geom, len(vertices))
        normals = _cached_normals(geom, vertices)
        matrix = np.asarray(transform, dtype=np.float64)
        if not np.allclose(matrix, np.eye(4)):
            vertices, faces, normals = _to_world(matrix, vertices, faces, normals)
        parts.append(_Part(_material_name(geom, str(geom_name)), vertices, faces, uv, normals))
    return parts


def _check_geometry(vertices: NDArray[np.float64], faces: NDArray[np.int64]) -> None:
    """Refuse vertices that are not finite 3-vectors and faces that are not triangles of them."""
    if vertices.ndim != 2 or vertices.shape[1] != 3:
        raise MeshFormatError("malformed mesh: vertices do not have three coordinates")
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise MeshFormatError("malformed mesh: faces are not triangles")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise MeshFormatError(
            f"malformed mesh: a face references vertex {int(faces.max())} "
            f"but there are only {len(vertices)} vertices"
        )
    if not np.all(np.isfinite(vertices)):
        raise MeshFormatError("malformed mesh: vertex coordinates contain NaN or infinity")


def _cached_normals(geom: Any, vertices: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """The file's vertex normals (trimesh caches the ones it read), if finite, one per vertex."""
    if "vertex_normals" in geom._cache:
        candidate = np.asarray(geom._cache["vertex_normals"], dtype=np.float64)
        if candidate.shape == vertices.shape and np.all(np.isfinite(candidate)):
            return candidate
    return None


def _to_world(
    matrix: NDArray[np.float64],
    vertices: NDArray[np.float64],
    faces: NDArray[np.int64],
    normals: NDArray[np.float64] | None,
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.float64] | None]:
    """Vertices, faces and normals moved by the node transform ``matrix`` (a mirroring
    one reverses the faces' winding)."""
    vertices = vertices @ matrix[:3, :3].T + matrix[:3, 3]
    if normals is not None:
        normals = normals @ np.linalg.inv(matrix[:3, :3])
    if np.linalg.det(matrix[:3, :3]) < 0:
        faces = faces[:, ::-1].copy()
    return vertices, faces, normals


def _uv_of(geom: Any, count: int) -> NDArray[np.float64] | None:
    uv = getattr(geom.visual, "uv", None)
    if uv is None:
        return None
    arr = np.asarray(uv, dtype=np.float64)
    if arr.shape != (count, 2) or not np.all(np.isfinite(arr)):
        return None
    return arr


def _material_name(geom: Any, fallback: str) -> str:
    material = getattr(geom.visual, "material", None)
    name = getattr(material, "name", None)
    return str(name) if name else fallback


def _merge(parts: list[_Part], fmt: str, limits: Limits, catalogue: Catalogue) -> RawMesh:
    # Finite, and within the range the arithmetic takes (before any of it: normals).
    check_coordinates(np.concatenate([part.vertices for part in parts]))
    names: list[str] = []
    described: list[Any] = []
    mats, verts, tris, uvs, normals, rows = [], [], [], [], [], []
    any_uv = any(p.uv is not None for p in parts)
    offset = 0
    for part in parts:
        name, material = catalogue.resolve(part.name)
        if name not in names:
            names.append(name)
            described.append(material)
        mats.append(np.full(len(part.faces), names.index(name), np.int32))
        verts.append(part.vertices)
        tris.append(part.faces + offset)
        offset += len(part.vertices)
        corner_uv = (
            part.uv[part.faces] if part.uv is not None else np.zeros((len(part.faces), 3, 2))
        )
        uvs.append(corner_uv)
        normals.append(_corner_normals(part))
        n = len(part.vertices)
        rows.append(
            np.concatenate(
                [
                    part.vertices,
                    part.uv if part.uv is not None else np.zeros((n, 2)),
                    part.normals if part.normals is not None else np.zeros((n, 3)),
                ],
                axis=1,
            )
        )
    vertices = np.concatenate(verts)
    triangles = np.concatenate(tris)
    limits.check_triangles(len(triangles))
    welded, inverse = weld(vertices)
    _, by_attributes = weld(np.concatenate(rows))
    if catalogue.interior is not None and INTERIOR_NAME not in names:
        names.append(INTERIOR_NAME)  # the mesh's cut-face style; no triangle uses it yet
        described.append(catalogue.interior)
    material_set = MaterialSet(tuple(described)) if any(described) else None
    return RawMesh(
        positions=welded,
        triangles=inverse.reshape(-1)[triangles].astype(np.int64),
        corner_uvs=np.concatenate(uvs).astype(np.float32) if any_uv else None,
        corner_normals=np.concatenate(normals).astype(np.float32),
        materials=np.concatenate(mats),
        material_names=tuple(names),
        file_vertices=len(vertices),
        file_parts=vertex_components(by_attributes[triangles], len(vertices)),
        format=fmt,
        material_set=material_set,
        material_notes=tuple(catalogue.notes),
    )


def _corner_normals(part: _Part) -> NDArray[np.float64]:
    """Per-corner unit normals: the file's where given, else area-weighted face normals."""
    if part.normals is not None:
        n = part.normals[part.faces]
    else:
        p = part.vertices[part.faces]
        face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        acc = np.zeros_like(part.vertices)
        for k in range(3):
            np.add.at(acc, part.faces[:, k], face)
        n = acc[part.faces]
    length = np.linalg.norm(n, axis=2, keepdims=True)
    safe = np.where(length > 0, length, 1.0)
    return np.where(length > 0, n / safe, np.array([0.0, 0.0, 1.0]))


def weld(vertices: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Merge identical rows (positions, or positions with attributes): (unique rows in
    lexicographic order, inverse)."""
    v = vertices + 0.0  # -0.0 -> 0.0
    order = np.lexsort(v.T[::-1])
    ordered = v[order]
    new = np.ones(len(v), bool)
    new[1:] = np.any(ordered[1:] != ordered[:-1], axis=1)
    ids = np.cumsum(new) - 1
    inverse = np.empty(len(v), np.int64)
    inverse[order] = ids
    return ordered[new], inverse
