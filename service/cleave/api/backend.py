"""The only module of the web layer that calls mesh preparation (``cleave.prep``) and the
fracture engine (``cleave.engine``). Routes and the core go through these functions, so
the domain APIs are wired in one place.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator
from types import ModuleType

from cleave.api.errors import ProblemError


class UnavailableError(ProblemError):
    """501: a part of the service this build does not have yet."""

    def __init__(self, what: str) -> None:
        super().__init__(
            501,
            f"{what} is not available in this build",
            slug="not-implemented",
            title="Not implemented",
        )


def module(name: str, attr: str) -> ModuleType:
    """Import ``name`` and check it has ``attr``; :class:`UnavailableError` otherwise."""
    try:
        mod = importlib.import_module(name)
    except ImportError:
        raise UnavailableError(f"{name}") from None
    if not hasattr(mod, attr):
        raise UnavailableError(f"{name}.{attr}")
    return mod


# -- mesh preparation ------------------------------------------------------------------

from dataclasses import dataclass  # noqa: E402
from typing import Any  # noqa: E402

from cleave.prep.model import PreparedMesh  # noqa: E402


@dataclass(frozen=True)
class Prepared:
    """A prepared mesh ready to store: its ID, artifact bytes and metadata."""

    id: str
    data: bytes
    mesh: PreparedMesh


def check_upload(
    data: bytes, filename: str | None, fmt: str | None, max_bytes: int, max_triangles: int
) -> str:
    """Cheap checks before any heavy work: size, emptiness, format, triangle estimate.

    Returns the mesh format. Raises :class:`~cleave.errors.MeshLimitError` (413) or
    :class:`~cleave.errors.MeshFormatError` (422).
    """
    from cleave.errors import MeshFormatError
    from cleave.prep.limits import Limits, check_triangle_estimate
    from cleave.prep.load import detect_format

    limits = Limits(max_file_bytes=max_bytes, max_triangles=max_triangles)
    limits.check_file_size(len(data))
    if not data:
        raise MeshFormatError("the mesh file is empty (0 bytes)")
    found = detect_format(data, f"upload.{fmt}" if fmt else filename)
    check_triangle_estimate(data, found, limits)
    return found


def prepare_params(max_bytes: int, max_triangles: int, max_hull_vertices: int | None) -> Any:
    """The :class:`cleave.prep.PrepareParams` for the service's limits and options."""
    from cleave.prep import DecomposeParams, Limits, PrepareParams

    decomposition = (
        DecomposeParams()
        if max_hull_vertices is None
        else DecomposeParams(max_vertices=max_hull_vertices)
    )
    return PrepareParams(
        decomposition=decomposition,
        limits=Limits(max_file_bytes=max_bytes, max_triangles=max_triangles),
    )


def expected_mesh_id(data: bytes, params: Any) -> str:
    """The ID preparing ``data`` with ``params`` will give (without preparing)."""
    import hashlib

    from cleave.prep import mesh_id

    return str(mesh_id(hashlib.sha256(data).hexdigest(), params.to_json()))


def prepare(data: bytes, fmt: str, params: Any, progress: Any) -> Prepared:
    """Prepare a mesh file into an artifact ready to store."""
    from cleave.prep import prepare_mesh, to_bytes

    mesh = prepare_mesh(data, f"upload.{fmt}", params, progress)
    blob = to_bytes(mesh)
    return Prepared(mesh.id, blob, mesh)


def mesh_meta(mesh: PreparedMesh, size: int, name: str | None) -> dict[str, Any]:
    """The metadata a stored mesh shows (``GET /v1/meshes/{id}``)."""
    return {
        "id": mesh.id,
        "name": name,
        "bytes": size,
        "source": mesh.source,
        "diagnosis": mesh.diagnosis,
        "repairs": list(mesh.repairs),
        "decomposition": mesh.decomposition,
        "volume": float(mesh.volume),
        "bounds": [[float(v) for v in row] for row in mesh.bounds],
        "triangles": mesh.surface.triangle_count,
    }


def load_prepared(data: bytes) -> PreparedMesh:
    """A stored artifact back as a :class:`PreparedMesh`."""
    from cleave.prep import from_bytes

    mesh: PreparedMesh = from_bytes(data)
    return mesh


# -- fracture ----------------------------------------------------------------------------


@dataclass(frozen=True)
class FragmentOut:
    """One fragment ready to send: its ID, JSON metadata and GLB."""

    id: str
    meta: dict[str, Any]
    glb: bytes


@dataclass(frozen=True)
class FractureParams:
    """A fracture request, engine-side (from the API's ``FractureRequest``)."""

    impact: tuple[float, float, float]
    direction: tuple[float, float, float] | None
    radius: float | None
    scale: float | None
    seed: int
    density: float
    options: dict[str, Any]

    def to_json(self) -> dict[str, Any]:
        """Canonical JSON (part of the result ID)."""
        return {
            "impact": list(self.impact),
            "direction": None if self.direction is None else list(self.direction),
            "radius": self.radius,
            "scale": self.scale,
            "seed": self.seed,
            "density": self.density,
            "options": self.options,
        }


def engine_version() -> str:
    """The engine's output version (part of every result ID)."""
    mod = module("cleave.engine", "fracture")
    return str(getattr(mod, "ENGINE_VERSION", getattr(mod, "__version__", "0")))


def fracture_stream(
    mesh: PreparedMesh, pattern: Any, params: FractureParams, parent: str | None = None
) -> Iterator[FragmentOut]:
    """Fragments of ``mesh`` cut by ``pattern`` as the engine makes them."""
    module("cleave.engine", "fracture")
    raise UnavailableError("cleave.engine.fracture wiring")


def result_glb(fragments: list[FragmentOut], meta: dict[str, Any]) -> bytes:
    """One GLB of every fragment (a node per fragment, physics in node extras)."""
    module("cleave.engine", "fracture")
    raise UnavailableError("cleave.engine GLB wiring")


def fragment_mesh(glb: bytes, meta: dict[str, Any]) -> PreparedMesh:
    """A stored fragment as a mesh the engine can fracture again."""
    module("cleave.engine", "fracture")
    raise UnavailableError("cleave.engine repeated fracture")


def warm(mesh: PreparedMesh | None, pattern: Any) -> dict[str, Any]:
    """Compile and exercise the engine once; what it reports about itself."""
    try:
        mod = module("cleave.engine", "fracture")
    except UnavailableError:
        return {"available": False}
    info: dict[str, Any] = {"available": True, "version": engine_version()}
    if mesh is not None:
        params = FractureParams((0.0, 0.0, 0.0), None, None, None, 0, 1.0, {})
        info["warm_fragments"] = sum(1 for _ in fracture_stream(mesh, pattern, params))
    del mod
    return info
