"""Reports for ``cleave mesh info`` / ``prepare --json``: raw meshes and prepared artifacts."""

from __future__ import annotations

from typing import Any

from cleave.prep.artifact import from_bytes, is_artifact
from cleave.prep.diagnose import diagnose
from cleave.prep.limits import Limits
from cleave.prep.load import load_mesh
from cleave.prep.model import PreparedMesh


def inspect_mesh(
    data: bytes, name: str | None = None, limits: Limits | None = None
) -> dict[str, Any]:
    """The diagnosis of a raw mesh file, or the summary of a prepared artifact."""
    if is_artifact(data):
        return prepared_summary(from_bytes(data))
    report = diagnose(load_mesh(data, name, limits))
    return {"kind": "mesh", **report}


def prepared_summary(prepared: PreparedMesh) -> dict[str, Any]:
    """A JSON summary of a prepared mesh: ID, counts, volume, repairs, decomposition."""
    s = prepared.surface
    return {
        "kind": "prepared",
        "id": prepared.id,
        "vertices": len(s.positions),
        "triangles": s.triangle_count,
        "generated_triangles": int(s.generated.sum()),
        "materials": list(s.material_names),
        "has_uvs": s.corner_uvs is not None,
        "bounds": prepared.bounds.tolist(),
        "volume": prepared.volume,
        "repairs": list(prepared.repairs),
        "decomposition": prepared.decomposition,
        "hulls": len(prepared.hulls),
        "grid_dims": None if prepared.grid is None else prepared.grid.dims.tolist(),
        "params": prepared.params,
        "source": prepared.source,
        "diagnosis": prepared.diagnosis,
    }
