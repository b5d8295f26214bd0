"""Fracture output: fragments (render mesh + physics) and the whole result."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cleave.engine._gc import paused
from cleave.engine.align import Alignment
from cleave.engine.glb import GlbNode, write_glb
from cleave.prep.model import ConvexPiece, SurfaceMesh

FloatArray = NDArray[np.float64]

#: Version of the fragment metadata schema (node ``extras``, streamed metadata).
SCHEMA_VERSION = 1


def _vec(a: FloatArray) -> list[float]:
    out: list[float] = np.asarray(a, dtype=np.float64).reshape(-1).tolist()
    return out


@dataclass(frozen=True, eq=False)
class Fragment:
    """One closed fragment: identity, render mesh (mesh coordinates) and physics data."""

    id: str
    parent_id: str
    cell: int
    island: int
    remainder: bool
    mesh: SurfaceMesh
    volume: float
    mass: float
    center_of_mass: FloatArray
    inertia: FloatArray
    hulls: tuple[ConvexPiece, ...]
    bonds: tuple[tuple[str, float], ...]
    linear_velocity: FloatArray
    angular_velocity: FloatArray
    exterior_area: float
    interior_area: float
    interior_material: int
    merged_cells: tuple[int, ...] = ()

    def metadata(self) -> dict[str, Any]:
        """The fragment's JSON metadata (also its GLB node ``extras``); hull vertices are
        relative to the centre of mass, like the GLB node's mesh."""
        com = self.center_of_mass
        return {
            "schema": SCHEMA_VERSION,
            "id": self.id,
            "parent_id": self.parent_id,
            "cell": self.cell,
            "island": self.island,
            "remainder": self.remainder,
            "merged_cells": list(self.merged_cells),
            "triangles": int(self.mesh.triangle_count),
            "volume": float(self.volume),
            "mass": float(self.mass),
            "center_of_mass": _vec(com),
            "inertia": np.asarray(self.inertia, dtype=np.float64).tolist(),
            "exterior_area": float(self.exterior_area),
            "interior_area": float(self.interior_area),
            "linear_velocity": _vec(self.linear_velocity),
            "angular_velocity": _vec(self.angular_velocity),
            "bonds": [{"fragment": fid, "area": float(a)} for fid, a in self.bonds],
            "hulls": [
                {
                    "vertices": (h.vertices - com).tolist(),
                    "triangles": np.asarray(h.triangles, dtype=np.int64).tolist(),
                }
                for h in self.hulls
            ],
        }

    def glb_node(self) -> GlbNode:
        """This fragment as a GLB node placed at its centre of mass."""
        return GlbNode(self.id, self.center_of_mass, self.mesh, self.metadata())

    def to_glb(self) -> bytes:
        """This fragment alone as a GLB (one node)."""
        with paused():
            return self._glb()

    def _glb(self) -> bytes:
        return write_glb(
            [self.glb_node()],
            self.mesh.material_names,
            self.interior_material,
            {"fragment": self.id},
            self.mesh.material_set,
        )


@dataclass(eq=False)
class FractureResult:
    """All fragments of one fracture request, with the request's identity and timings."""

    id: str
    source_id: str
    pattern_id: str
    alignment: Alignment
    fragments: list[Fragment]
    request: dict[str, Any]
    timings: dict[str, float] = field(default_factory=dict)
    fallback: bool = False

    def summary(self) -> dict[str, Any]:
        """Counts, volumes and timings as JSON."""
        return {
            "schema": SCHEMA_VERSION,
            "id": self.id,
            "source": self.source_id,
            "pattern": self.pattern_id,
            "alignment": self.alignment.to_json(),
            "request": self.request,
            "fragments": len(self.fragments),
            "remainder_fragments": sum(1 for f in self.fragments if f.remainder),
            "triangles": sum(f.mesh.triangle_count for f in self.fragments),
            "volume": float(sum(f.volume for f in self.fragments)),
            "mass": float(sum(f.mass for f in self.fragments)),
            "kernel": "manifold" if self.fallback else self.request["options"]["kernel"],
            "timings_ms": {k: round(v * 1e3, 3) for k, v in self.timings.items()},
        }

    def to_glb(self) -> bytes:
        """The whole result as one GLB: a node per fragment, physics in node extras."""
        if not self.fragments:
            names: tuple[str, ...] = ("default",)
            interior = 0
            material_set = None
        else:
            names = self.fragments[0].mesh.material_names
            interior = self.fragments[0].interior_material
            material_set = self.fragments[0].mesh.material_set
        extras = {"result": self.id, "source": self.source_id, "pattern": self.pattern_id}
        with paused():
            nodes = [f.glb_node() for f in self.fragments]
            return write_glb(nodes, names, interior, extras, material_set)
