"""Mesh preparation: import, diagnose, repair, convex decomposition, prepared-mesh artifact.

Public API::

    prepare_mesh(data, name=None, params=None, progress=None) -> PreparedMesh
    inspect_mesh(data, name=None, limits=None) -> dict          # the `cleave mesh info` report
    load_mesh(data, name=None, limits=None) -> RawMesh
    diagnose(raw) -> dict
    repair(raw) -> Repaired
    write_artifact(prepared, path) / read_artifact(path) / to_bytes / from_bytes
"""

from __future__ import annotations

from cleave.prep.accel import TriangleGrid, build_grid
from cleave.prep.artifact import (
    FORMAT_VERSION,
    from_bytes,
    is_artifact,
    mesh_id,
    read_artifact,
    to_bytes,
    write_artifact,
)
from cleave.prep.decompose import DecomposeParams, decompose
from cleave.prep.diagnose import diagnose
from cleave.prep.info import inspect_mesh, prepared_summary
from cleave.prep.limits import Limits
from cleave.prep.load import RawMesh, load_mesh
from cleave.prep.model import ConvexPiece, PreparedMesh, SurfaceMesh
from cleave.prep.prepare import PrepareParams, prepare_mesh
from cleave.prep.repair import Repaired, repair

__all__ = [
    "FORMAT_VERSION",
    "ConvexPiece",
    "DecomposeParams",
    "Limits",
    "PrepareParams",
    "PreparedMesh",
    "RawMesh",
    "Repaired",
    "SurfaceMesh",
    "TriangleGrid",
    "build_grid",
    "decompose",
    "diagnose",
    "from_bytes",
    "inspect_mesh",
    "is_artifact",
    "load_mesh",
    "mesh_id",
    "prepare_mesh",
    "prepared_summary",
    "read_artifact",
    "repair",
    "to_bytes",
    "write_artifact",
]
