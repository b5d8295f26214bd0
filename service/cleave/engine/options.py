"""Request options of a fracture (everything but the mesh, the pattern and the impact)."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from cleave.errors import FractureError


@dataclass(frozen=True)
class FractureOptions:
    """Tunable parameters of a fracture; every field has a sensible default.

    * ``density`` — mass per unit volume (mesh units);
    * ``min_volume`` — islands below this fraction of the source volume are merged into
      the neighbouring fragment they touch most (never dropped);
    * ``interior_uv_scale`` — mesh units per UV unit of the planar-projected UVs of cut
      faces (NVIDIA Blast style);
    * ``hull_vertices`` — vertex budget of every collision hull (4..255);
    * ``speed`` — initial speed (mesh units/s) of a fragment at the impact point;
      ``falloff`` — distance (mesh units; default: the pattern scale) at which it halves
      (``w = 1 / (1 + (d / falloff)^2)``); ``spread`` — 0: every fragment moves along the
      impact direction, 1: radially away from the impact; ``spin`` — factor on the
      angular velocity of the impulse's moment about the centre of mass;
    * ``kernel`` — ``"auto"`` (fast kernel, verified, else manifold3d) or ``"manifold"``.
    """

    density: float = 1000.0
    min_volume: float = 1e-5
    interior_uv_scale: float = 1.0
    hull_vertices: int = 64
    speed: float = 5.0
    falloff: float | None = None
    spread: float = 0.5
    spin: float = 1.0
    kernel: str = "auto"

    def __post_init__(self) -> None:
        for name in ("density", "interior_uv_scale"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise FractureError(f"{name} must be a positive number, got {value!r}")
        for name in ("min_volume", "speed", "spread", "spin"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise FractureError(f"{name} must be a non-negative number, got {value!r}")
        if self.spread > 1:
            raise FractureError(f"spread must be between 0 and 1, got {self.spread!r}")
        if self.falloff is not None and not (math.isfinite(self.falloff) and self.falloff > 0):
            raise FractureError(f"falloff must be a positive number, got {self.falloff!r}")
        if not isinstance(self.hull_vertices, int) or not 4 <= self.hull_vertices <= 255:
            raise FractureError(f"hull_vertices must be 4..255, got {self.hull_vertices!r}")
        if self.kernel not in ("auto", "manifold"):
            raise FractureError(f"kernel must be 'auto' or 'manifold', got {self.kernel!r}")

    def to_json(self) -> dict[str, object]:
        """The options as plain JSON (part of the result's identity)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}
