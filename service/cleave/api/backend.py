"""The only module of the web layer that calls mesh preparation (``cleave.prep``) and the
fracture engine (``cleave.engine``). Routes and the core go through these functions, so
the domain APIs are wired in one place.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from cleave.prep.model import PreparedMesh

if TYPE_CHECKING:
    from cleave.engine import FractureOptions, FractureRequest

# -- mesh preparation ------------------------------------------------------------------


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
    """One fragment ready to send: its ID, JSON metadata, GLB and encoded ``FRAG`` frame
    (encoded in the worker, so the event loop only writes bytes)."""

    id: str
    meta: dict[str, Any]
    glb: bytes
    frame: bytes

    @classmethod
    def make(cls, id: str, meta: dict[str, Any], glb: bytes) -> FragmentOut:
        """A fragment with its frame encoded."""
        from cleave.api import frames

        return cls(id, meta, glb, frames.fragment(meta, glb))


def fracture_request(
    impact: tuple[float, float, float],
    direction: tuple[float, float, float] | None,
    radius: float | None,
    scale: float | None,
    seed: int,
    options: dict[str, Any],
) -> FractureRequest:
    """The engine's :class:`~cleave.engine.FractureRequest` of an API request (options
    validated; FractureError)."""
    from cleave.engine import FractureOptions, FractureRequest

    return FractureRequest(impact, direction, radius, scale, seed, FractureOptions(**options))


def engine_options(options: dict[str, Any]) -> FractureOptions:
    """The engine's :class:`~cleave.engine.FractureOptions` (validated; FractureError)."""
    from cleave.engine import FractureOptions

    return FractureOptions(**options)


def result_id(source: str, pattern_id: str, request: FractureRequest) -> str:
    """The result ID the engine will stamp on this fracture (computed without running it)."""
    from cleave.engine import result_id

    return result_id(source, pattern_id, request)


def fragment_out(fragment: Any, compact: bool = False) -> FragmentOut:
    """An engine fragment as frame material: metadata and its own GLB (compact: see
    :mod:`cleave.engine.output.compact`)."""
    meta = dict(fragment.metadata(compact))
    meta["interior_material"] = int(fragment.interior_material)
    return FragmentOut.make(str(fragment.id), meta, bytes(fragment.to_glb(compact)))


class Run:
    """One fracture, run in a worker: iterate it for fragments as they are made, then
    :meth:`result_glb` and :meth:`sources` for storing the result."""

    def __init__(self, target: PreparedMesh, pattern: Any, request: FractureRequest) -> None:
        self.target = target
        self.pattern = pattern
        self.request = request
        self.stream: Any = None

    def __iter__(self) -> Iterator[FragmentOut]:
        from cleave.engine import fracture_stream

        self.stream = fracture_stream(self.target, self.pattern, self.request)
        compact = self.request.options.compact
        for fragment in self.stream.fragments():
            yield fragment_out(fragment, compact)

    @property
    def fallback(self) -> dict[str, str] | None:
        """Why the fast kernel was not used (``None`` on the fast path)."""
        reason: dict[str, str] | None = None if self.stream is None else self.stream.fallback
        return reason

    def summary(self) -> dict[str, Any]:
        """The engine's result summary (counts, volumes, timings)."""
        summary: dict[str, Any] = self.stream.result().summary()
        return summary

    def result_glb(self) -> bytes:
        """The whole result as one GLB (a node per fragment, physics in node extras)."""
        return bytes(self.stream.result().to_glb())

    def sources(self) -> Iterator[tuple[str, bytes]]:
        """``(fragment ID, prepared-mesh artifact)`` of every fragment, so each can be
        fractured again by its ID without re-running preparation."""
        from cleave.prep import to_bytes

        for f in self.stream.result().fragments:
            positions = f.mesh.positions
            bounds = np.stack([positions.min(axis=0), positions.max(axis=0)])
            mesh = PreparedMesh(
                id=f.id,
                surface=f.mesh,
                volume=float(f.volume),
                bounds=bounds,
                hulls=tuple(f.hulls),
                source={"fragment": f.id, "parent": f.parent_id, "cell": f.cell},
            )
            yield f.id, bytes(to_bytes(mesh))


@dataclass(frozen=True)
class Finished:
    """A run whose fragments are all made: what storing its result takes (``glb``: the
    result's GLB when already encoded)."""

    id: str
    source: str
    pattern_id: str
    run: Run
    fragments: list[FragmentOut]
    timings: dict[str, float]
    glb: bytes | None = None


def set_engine_threads(threads: int | None) -> None:
    """Split one fracture over ``threads`` (1 to 8); ``None``: the environment's setting."""
    from cleave.engine import set_engine_threads as set_threads

    set_threads(threads)


def warm(mesh: PreparedMesh | None, pattern: Any) -> dict[str, Any]:
    """Compile and exercise the engine once on ``mesh``; what it reports about itself."""
    from cleave.api.sample import FINE_SUBDIVISIONS, sample_obj
    from cleave.engine import ENGINE_VERSION, SCHEMA_VERSION
    from cleave.engine.warmup import parts_fracture, warm_kernels
    from cleave.prep import prepare_mesh

    info: dict[str, Any] = {"version": f"{ENGINE_VERSION}.{SCHEMA_VERSION}"}
    warm_kernels()
    info["warm_parts_fragments"] = parts_fracture(
        prepare_mesh(sample_obj(FINE_SUBDIVISIONS), "fine.obj")
    )
    if mesh is not None and pattern is not None:
        top = np.asarray(mesh.bounds, dtype=np.float64)
        impact = (float(top[:, 0].mean()), float(top[:, 1].mean()), float(top[1, 2]))
        run = Run(mesh, pattern, fracture_request(impact, (0.0, 0.0, -1.0), None, None, 0, {}))
        info["warm_fragments"] = sum(1 for _ in run)
        info["warm_ms"] = run.summary().get("timings_ms", {})
    return info
