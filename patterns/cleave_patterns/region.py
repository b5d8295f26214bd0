"""The pattern space: a bounded region in the pattern frame.

Frame convention (every pattern, every kind):

* the origin is the impact point;
* ``+z`` is the impact direction, pointing *into* the object;
* lengths are in pattern units: the region spans ``[-1, 1]`` along every axis; at
  request time the engine scales it by the request's ``scale`` (the pattern's
  half-size in mesh units), spins it about ``z`` and moves it to the impact.

Regions:

* ``cube`` — the cube ``[-1, 1]^3`` (volume 8);
* ``sphere`` — the unit ball, represented exactly as the convex polyhedron inscribed
  in it with 320 triangular faces (a twice-subdivided icosahedron, volume ≈ 4.0470):
  cells are clipped to that polyhedron, so their volumes sum to its volume.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from cleave_geometry import ConvexPolytope, cube, geodesic_sphere
from cleave_patterns.errors import PatternError

RegionKind = Literal["cube", "sphere"]
REGION_KINDS: tuple[RegionKind, ...] = ("cube", "sphere")


@dataclass(frozen=True)
class Region:
    """A pattern region; ``kind`` is ``"cube"`` or ``"sphere"`` (see module docs)."""

    kind: RegionKind = "cube"

    def __post_init__(self) -> None:
        if self.kind not in REGION_KINDS:
            raise PatternError(
                f"unknown region {self.kind!r}; expected one of {', '.join(REGION_KINDS)}"
            )

    @property
    def polytope(self) -> ConvexPolytope:
        """The region as an exact convex polytope."""
        return _polytope(self.kind)

    @property
    def volume(self) -> float:
        """Volume of the region's polytope."""
        return self.polytope.volume

    @property
    def inradius(self) -> float:
        """Radius of the largest origin-centred ball inside the region."""
        return float(np.min(self.polytope.offsets))

    def contains(self, points: NDArray[np.float64], margin: float = 0.0) -> NDArray[np.bool_]:
        """Mask of points at least ``margin`` inside the region."""
        return self.polytope.contains(points, tol=-margin)

    def sample(self, rng: np.random.Generator, count: int) -> NDArray[np.float64]:
        """``count`` points uniform in the region (rejection from the bounding cube)."""
        out = np.empty((0, 3))
        while len(out) < count:
            batch = rng.uniform(-1.0, 1.0, size=(max(16, 2 * (count - len(out))), 3))
            out = np.vstack([out, batch[self.contains(batch, margin=1e-9)]])
        return out[:count]

    def to_json(self) -> dict[str, Any]:
        """The region as stored in pattern metadata."""
        return {"kind": self.kind, "half_size": 1.0}

    @classmethod
    def from_json(cls, data: Any) -> Region:
        """Inverse of :meth:`to_json`; raises :class:`PatternError` on anything else."""
        if not isinstance(data, dict) or data.get("half_size") != 1.0:
            raise PatternError(f"unsupported region description {data!r}")
        kind = data.get("kind")
        if kind not in REGION_KINDS:
            raise PatternError(f"unknown region {kind!r}")
        return cls(kind)


@cache
def _polytope(kind: str) -> ConvexPolytope:
    return cube(1.0) if kind == "cube" else geodesic_sphere(1.0, subdivisions=2)
