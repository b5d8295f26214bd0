"""Fracture output: fragments (render mesh + physics) and the whole result."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import orjson
from numpy.typing import NDArray

from cleave.engine._gc import paused
from cleave.engine.output.glb import GlbNode, write_glb
from cleave.engine.output.gltf_physics import BodyPhysics, principal_inertia
from cleave.engine.placement.align import Alignment
from cleave.prep.model import ConvexPiece, SurfaceMesh
from cleave_geometry.triangles import enclosed_volumes

FloatArray = NDArray[np.float64]

#: Version of the fragment metadata schema (node ``extras``, streamed metadata). 2: the
#: GLB carries the rigid bodies as OMI_physics_body / OMI_physics_shape, its node
#: ``extras`` only the summary; the metadata adds the principal inertia
#: (``inertia_diagonal``, ``inertia_orientation``).
SCHEMA_VERSION = 2


def _float32_text(a: FloatArray) -> list[Any]:
    """``a`` rounded to float32, as nested lists of the floats its shortest float32
    decimals read as (short JSON: ``0.012345679``, not ``0.012345679104328156``)."""
    text = orjson.dumps(np.asarray(a, dtype=np.float32), option=orjson.OPT_SERIALIZE_NUMPY)
    out: list[Any] = orjson.loads(text)
    return out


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

    def extras(self) -> dict[str, Any]:
        """The compact summary in the GLB node ``extras``: identity, volume, mass, areas and
        bonds (the node's physics extensions carry the rigid body itself)."""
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
            "exterior_area": float(self.exterior_area),
            "interior_area": float(self.interior_area),
            "bonds": [{"fragment": fid, "area": float(a)} for fid, a in self.bonds],
        }

    def metadata(self, compact: bool = False) -> dict[str, Any]:
        """The fragment's JSON metadata (FRAG frames, the API): :meth:`extras` with the mass
        properties, velocities and the convex collision shapes (``hulls``: vertices relative
        to the centre of mass, like the GLB node's mesh; outward triangles). ``compact``:
        the hulls' vertices at float32 precision (the GLB's), as their shortest decimals."""
        com = self.center_of_mass
        principal = principal_inertia(self.inertia) or ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])
        return {
            **self.extras(),
            "center_of_mass": _vec(com),
            "inertia": np.asarray(self.inertia, dtype=np.float64).tolist(),
            "inertia_diagonal": principal[0],
            "inertia_orientation": principal[1],
            "linear_velocity": _vec(self.linear_velocity),
            "angular_velocity": _vec(self.angular_velocity),
            "hulls": [
                {
                    "vertices": _float32_text(h.vertices - com)
                    if compact
                    else (h.vertices - com).tolist(),
                    "triangles": np.asarray(h.triangles, dtype=np.int64).tolist(),
                }
                for h in self.hulls
            ],
        }

    def body(self) -> BodyPhysics:
        """This fragment as a rigid body (mesh coordinates)."""
        return BodyPhysics(
            self.mass, self.inertia, self.linear_velocity, self.angular_velocity, self.hulls
        )

    def glb_node(self) -> GlbNode:
        """This fragment as a GLB node placed at its centre of mass: the summary in
        ``extras``, the rigid body as standard glTF physics."""
        return GlbNode(self.id, self.center_of_mass, self.mesh, self.extras(), self.body())

    def to_glb(self, compact: bool = False) -> bytes:
        """This fragment alone as a GLB (one node); ``compact``: quantized and compressed
        (:mod:`cleave.engine.output.compact`)."""
        with paused():
            return _compacted(self._glb()) if compact else self._glb()

    def _glb(self) -> bytes:
        return write_glb(
            [self.glb_node()],
            self.mesh.material_names,
            self.interior_material,
            {"fragment": self.id},
            self.mesh.material_set,
        )


def shape_summary(fragments: list[Fragment]) -> dict[str, Any]:
    """The collision shapes in numbers: how many (in all, at most per fragment), the most
    vertices of one, and the shapes' summed volume over their fragment's (median, p90,
    max less one: an upper bound of the excess, as shapes of one fragment may overlap).
    ``cleave fracture --json`` adds the exact figures (``collision_check``)."""
    volumes = iter(
        enclosed_volumes([(h.vertices, h.triangles) for f in fragments for h in f.hulls])
    )
    shape_volumes = [sum(next(volumes) for _ in f.hulls) for f in fragments]
    ratios = sorted(
        v / f.volume - 1.0 for f, v in zip(fragments, shape_volumes, strict=True) if f.volume > 0
    )
    counts = [len(f.hulls) for f in fragments]

    def pick(q: float) -> float | None:
        return round(float(np.percentile(ratios, q)), 6) if ratios else None

    return {
        "shapes": int(sum(counts)),
        "max_shapes_per_fragment": max(counts, default=0),
        "max_shape_vertices": max((len(h.vertices) for f in fragments for h in f.hulls), default=0),
        "shape_volume_excess": {"median": pick(50), "p90": pick(90), "max": pick(100)},
    }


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
    #: why the fast kernel was not used (``check``, ``detail``); ``None`` on the fast path
    fallback: dict[str, str] | None = None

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
            "fallback": self.fallback,
            "collision": shape_summary(self.fragments),
            "timings_ms": {k: round(v * 1e3, 3) for k, v in self.timings.items()},
        }

    def to_glb(self) -> bytes:
        """The whole result as one GLB: a node per fragment, each a rigid body (compact
        when the request's options say so)."""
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
            glb = write_glb(nodes, names, interior, extras, material_set)
            return _compacted(glb) if self.request["options"].get("compact") else glb


def _compacted(glb: bytes) -> bytes:
    """:func:`cleave.engine.output.compact.compact_glb` (imported on first use: its
    encoder is the service extra's ``meshopt``)."""
    from cleave.engine.output.compact import compact_glb

    return compact_glb(glb)
