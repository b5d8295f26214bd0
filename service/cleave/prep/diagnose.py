"""Diagnosis of an imported mesh: the JSON report of ``cleave mesh info``."""

from __future__ import annotations

from typing import Any

import numpy as np

from cleave.errors import MeshError
from cleave.prep import topology as topo
from cleave.prep.intersect import self_intersection_report
from cleave.prep.load import RawMesh
from cleave.prep.repair import Repaired, repair


def diagnose(mesh: RawMesh, outcome: Repaired | MeshError | None = None) -> dict[str, Any]:
    """Counts, topology defects, closedness, volume and the repair plan for ``mesh``.

    ``plan`` lists what preparation will do (the repairs, in words) or, under
    ``refusal``, why it will refuse the mesh. ``outcome`` is the result of
    :func:`~cleave.prep.repair.repair` when the caller already has it.
    """
    tris = mesh.triangles
    table = topo.edge_table(tris)
    n_bodies, _ = topo.bodies(tris, len(mesh.positions))
    n_sheets, labels = topo.sheets(tris, table)
    loops = topo.boundary_loops(tris, table)
    _flips, conflicts = topo.orientation_flips(tris, table)
    inconsistent = _inconsistent_edges(tris, table)
    degenerate = topo.degenerate_triangles(mesh.positions, tris)
    boundary = int(np.count_nonzero(table.boundary))
    non_manifold = int(np.count_nonzero(table.non_manifold))
    closed = boundary == 0 and non_manifold == 0
    report: dict[str, Any] = {
        "format": mesh.format,
        "file_vertices": mesh.file_vertices,
        "vertices": len(mesh.positions),
        "triangles": len(tris),
        "materials": list(mesh.material_names),
        "has_uvs": mesh.corner_uvs is not None,
        "bounds": [mesh.positions.min(axis=0).tolist(), mesh.positions.max(axis=0).tolist()],
        "bodies": n_bodies,
        "file_parts": mesh.file_parts,
        "sheets": n_sheets,
        "boundary_edges": boundary,
        "boundary_loops": len(loops),
        "non_manifold_edges": non_manifold,
        "degenerate_triangles": int(np.count_nonzero(degenerate)),
        "winding_consistent": inconsistent == 0,
        "inconsistent_edges": inconsistent,
        "orientable": conflicts == 0,
        "closed": closed,
        "volume": topo.signed_volume(mesh.positions, tris) if closed else None,
        "self_intersections": {
            **self_intersection_report(mesh.positions, tris),
            **_overlaps(mesh, labels, n_sheets),
        },
    }
    if outcome is None:
        try:
            outcome = repair(mesh)
        except MeshError as exc:
            outcome = exc
    if isinstance(outcome, MeshError):
        report["preparable"] = False
        report["refusal"] = str(outcome)
        report["plan"] = []
        report["repaired_volume"] = None
        report["shells"] = report["cavities"] = None
    else:
        report["preparable"] = True
        report["refusal"] = None
        report["plan"] = outcome.repairs or ["none: closed 2-manifold, used as is"]
        crossing = report["self_intersections"]["crossing_triangle_pairs"]
        if crossing and outcome.unchanged:
            report["plan"].append(
                f"note: {crossing} triangle pairs cross each other; a closed mesh is kept as "
                "is (manifold3d accepts it), so parts that pass through each other stay so"
            )
        report["repaired_volume"] = outcome.volume
        report["shells"] = outcome.shells  # closed shells after repair
        report["cavities"] = outcome.cavities  # of them, inward ones bounding a cavity
        if outcome.cavities:
            report["plan"].append(
                f"note: cavities kept hollow ({outcome.cavities} of the {outcome.shells} "
                "closed shells lie inside an odd number of others and face inward)"
            )
    report["actions"] = _actions(report, outcome)
    return report


def _actions(report: dict[str, Any], outcome: Repaired | MeshError) -> dict[str, str]:
    """What preparation does about each defect found (keyed like the report's counts)."""
    if isinstance(outcome, MeshError):
        return {"mesh": f"refused: {outcome}"}
    done = " ".join(outcome.repairs)
    actions: dict[str, str] = {}
    if report["boundary_loops"]:
        actions["boundary_loops"] = "each loop is capped with generated triangles (interior)"
    if report["non_manifold_edges"]:
        actions["non_manifold_edges"] = (
            "split into sheets, each capped; parts with no volume are dropped"
        )
    if report["degenerate_triangles"]:
        actions["degenerate_triangles"] = (
            "repeated-vertex ones removed"
            if "degenerate" in done
            else "kept (zero area, topologically needed)"
        )
    if not report["winding_consistent"]:
        actions["winding"] = "re-wound consistently; shells face outward, cavities inward"
    if report["bodies"] > 1 or report["sheets"] > 1:
        actions["bodies"] = (
            "overlapping parts united with manifold3d" if "united" in done else "kept as parts"
        )
    crossing = report["self_intersections"]["crossing_triangle_pairs"]
    if crossing:
        actions["self_intersections"] = (
            "kept: the closed mesh is used as is"
            if outcome.unchanged
            else "crossings between parts resolved by the union; within a part they are kept"
        )
    if not actions:
        actions["mesh"] = "used as is"
    return actions


def _inconsistent_edges(tris: topo.IntArray, table: topo.EdgeTable) -> int:
    """Manifold edges traversed twice in the same direction (winding flips across them)."""
    he = topo.half_edges(tris)
    forward = he[:, 0] < he[:, 1]
    two = table.counts[table.half_edge] == 2
    per_edge = np.bincount(table.half_edge[two], weights=forward[two], minlength=len(table.counts))
    return int(np.count_nonzero((table.counts == 2) & (per_edge != 1)))


def _overlaps(mesh: RawMesh, labels: topo.IntArray, count: int) -> dict[str, Any]:
    """Pairs of sheets whose bounding boxes overlap (parts that may pass through each other)."""
    if count < 2:
        return {"overlapping_sheet_pairs": 0}
    lo = np.full((count, 3), np.inf)
    hi = np.full((count, 3), -np.inf)
    pts = mesh.positions[mesh.triangles]
    np.minimum.at(lo, labels, pts.min(axis=1))
    np.maximum.at(hi, labels, pts.max(axis=1))
    pairs = topo.box_overlap_pairs(lo, hi)
    return {"overlapping_sheet_pairs": None if pairs is None else len(pairs)}
