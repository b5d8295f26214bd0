"""How well a result's collision shapes fit its fragments, measured exactly (manifold3d
booleans): per fragment the union of its shapes over its volume (excess) and the part of
it they cover (coverage), and how much different fragments' shapes overlap."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import manifold3d as m3
import numpy as np
from numpy.typing import NDArray

from cleave.engine.model import Fragment


def _manifold(vertices: NDArray[np.float64], triangles: NDArray[np.integer]) -> Any:
    mesh = m3.Mesh64(
        np.array(vertices, dtype=np.float64, order="C"),
        np.array(triangles, dtype=np.uint64, order="C"),
    )
    return m3.Manifold(mesh)


def _percentile(values: Sequence[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


def collision_report(fragments: Sequence[Fragment], mesh_volume: float) -> dict[str, Any]:
    """The fit of the fragments' shapes: excess (median, p90, max; broken fragments and
    remainders apart), the least coverage, and the overlap of different fragments'
    shapes as a fraction of ``mesh_volume``. Costs a few booleans per fragment."""
    excess: list[float] = []
    remainder: list[float] = []
    coverage: list[float] = []
    unions = []
    for f in fragments:
        body = _manifold(f.mesh.positions, f.mesh.triangles)
        shapes = [_manifold(h.vertices, h.triangles) for h in f.hulls]
        union = m3.Manifold.batch_boolean(shapes, m3.OpType.Add) if shapes else m3.Manifold()
        unions.append(union)
        volume = float(body.volume())
        if volume <= 0:
            continue
        (remainder if f.remainder else excess).append(float(union.volume()) / volume - 1.0)
        coverage.append(float((body ^ union).volume()) / volume)
    together = m3.Manifold.batch_boolean(unions, m3.OpType.Add) if unions else m3.Manifold()
    overlap = sum(float(u.volume()) for u in unions) - float(together.volume())
    counts = [len(f.hulls) for f in fragments]
    return {
        "shapes": int(sum(counts)),
        "max_shapes_per_fragment": max(counts, default=0),
        "max_shape_vertices": max((len(h.vertices) for f in fragments for h in f.hulls), default=0),
        "excess_median": _percentile(excess, 50),
        "excess_p90": _percentile(excess, 90),
        "excess_max": max(excess, default=None),
        "remainder_excess_max": max(remainder, default=None),
        "coverage_min": min(coverage, default=None),
        "overlap": overlap / mesh_volume if mesh_volume > 0 else 0.0,
    }
