"""The preparation pipeline: bytes → import → diagnose → repair → decompose → artifact."""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cleave.errors import MeshError
from cleave.prep.accel import build_grid
from cleave.prep.artifact import FORMAT_VERSION, mesh_id
from cleave.prep.decompose import DecomposeParams, decompose
from cleave.prep.diagnose import diagnose
from cleave.prep.intersect import crossing_pairs
from cleave.prep.limits import Limits
from cleave.prep.load import RawMesh, load_mesh
from cleave.prep.model import PreparedMesh, SurfaceMesh
from cleave.prep.repair import Repaired, repair
from cleave.prep.resources import Resources
from cleave.prep.union import to_manifold
from cleave_geometry.canonical import canonical_json

ProgressCallback = Callable[[float], None]

#: Bumped when preparation would produce different output for the same input. 3: shells
#: are oriented by nesting (cavities kept, not filled) and the decomposition reports them.
PIPELINE_VERSION = 3


@dataclass(frozen=True)
class PrepareParams:
    """Preparation parameters. ``decomposition`` is part of the mesh ID; ``limits`` only
    decide whether a file is accepted, so they are not."""

    decomposition: DecomposeParams = field(default_factory=DecomposeParams)
    limits: Limits = field(default_factory=Limits)

    def __post_init__(self) -> None:
        d = self.decomposition
        if not 4 <= d.max_vertices <= 255:
            raise MeshError(f"max_vertices must be 4…255, not {d.max_vertices}")
        if not 0 < d.tolerance <= 10:
            raise MeshError(f"tolerance must be in (0, 10], not {d.tolerance}")
        if not 1 <= d.max_pieces <= 4096:
            raise MeshError(f"max_pieces must be 1…4096, not {d.max_pieces}")
        if not 0 <= d.merge_tolerance <= 1:
            raise MeshError(f"merge_tolerance must be in [0, 1], not {d.merge_tolerance}")

    def to_json(self) -> dict[str, Any]:
        """The output-affecting parameters as JSON (hashed into the mesh ID)."""
        return {"decomposition": self.decomposition.to_json(), "pipeline": PIPELINE_VERSION}


def prepare_mesh(
    data: bytes,
    name: str | None = None,
    params: PrepareParams | None = None,
    progress: ProgressCallback | None = None,
    resources: Resources | None = None,
) -> PreparedMesh:
    """Prepare mesh file bytes for fracture; ``name`` is a filename or media type;
    ``resources`` the files beside it (materials, textures: see :func:`load_mesh`), whose
    contents are part of the mesh ID.

    Raises :class:`~cleave.errors.MeshFormatError` / :class:`~cleave.errors.MeshLimitError`
    for unreadable or oversized input and :class:`~cleave.errors.MeshError` when the mesh
    cannot be made fracturable (for example a flat mesh with no volume).
    """
    params = PrepareParams() if params is None else params
    report = progress if progress is not None else (lambda _f: None)
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    raw = load_mesh(data, name, params.limits, resources)
    timings["load"] = time.perf_counter() - t0
    report(0.05)
    t = time.perf_counter()
    try:
        repaired: Repaired | MeshError = repair(raw)
    except MeshError as exc:
        repaired = exc
    diagnosis = diagnose(raw, repaired)
    if isinstance(repaired, MeshError):
        raise repaired
    timings["repair"] = time.perf_counter() - t
    report(0.15)
    surface = _surface(repaired, raw)
    manifold = to_manifold(surface.positions, surface.triangles)
    status = manifold.status().name  # type: ignore[attr-defined]
    if status != "NoError":
        raise MeshError(f"repair did not produce a valid closed manifold (manifold3d: {status})")
    if not manifold.volume() > 0:  # type: ignore[attr-defined]
        raise MeshError("the mesh encloses no volume after repair, so it cannot be fractured")
    if diagnosis["self_intersections"].get("crossing_triangle_pairs") and not repaired.unchanged:
        left = crossing_pairs(surface.positions, surface.triangles)
        diagnosis["after_repair"] = {"crossing_triangle_pairs": None if left is None else len(left)}
    t = time.perf_counter()
    hulls, decomposition = decompose(
        manifold, params.decomposition, lambda f: report(0.15 + 0.8 * f)
    )
    timings["decompose"] = time.perf_counter() - t
    t = time.perf_counter()
    grid = build_grid(surface.positions, surface.triangles)
    timings["grid"] = time.perf_counter() - t
    decomposition["timings"] = {k: round(v, 3) for k, v in timings.items()}
    source_hash = source_digest(data, raw.resources)
    pjson = params.to_json()
    bounds = np.stack([surface.positions.min(axis=0), surface.positions.max(axis=0)])
    prepared = PreparedMesh(
        id=mesh_id(source_hash, pjson),
        surface=surface,
        volume=repaired.volume,
        bounds=_frozen(bounds),
        hulls=hulls,
        diagnosis=diagnosis,
        repairs=(*repaired.repairs, *raw.material_notes),
        decomposition=decomposition,
        params=pjson,
        source={
            "format": raw.format,
            "bytes": len(data),
            "sha256": source_hash,
            "artifact_format_version": FORMAT_VERSION,
            **({"resources": dict(raw.resources)} if raw.resources else {}),
        },
        grid=grid,
    )
    report(1.0)
    return prepared


def _frozen(a: NDArray[Any]) -> NDArray[Any]:
    out = np.ascontiguousarray(a)
    out.flags.writeable = False
    return out


def source_digest(data: bytes, resources: tuple[tuple[str, str], ...] = ()) -> str:
    """The source's SHA-256: of the file alone, or — when companion files were read from
    beside it — of the canonical JSON of the file's hash and theirs (name → SHA-256)."""
    own = hashlib.sha256(data).hexdigest()
    if not resources:
        return own
    key = canonical_json({"file": own, "resources": dict(resources)})
    return hashlib.sha256(key).hexdigest()


def _surface(r: Repaired, raw: RawMesh) -> SurfaceMesh:
    return SurfaceMesh(
        positions=_frozen(r.positions.astype(np.float64)),
        triangles=_frozen(r.triangles.astype(np.int32)),
        corner_uvs=None if r.corner_uvs is None else _frozen(r.corner_uvs.astype(np.float32)),
        corner_normals=_frozen(r.corner_normals.astype(np.float32)),
        materials=_frozen(r.materials.astype(np.int32)),
        generated=_frozen(r.generated.astype(np.bool_)),
        material_names=r.material_names,
        material_set=raw.material_set,
    )
