"""A fracture request as one frozen value, and the one ID scheme of its result.

The HTTP API's request body, the CLI's flags and the variant builder all become a
:class:`FractureRequest`; the engine consumes nothing else. A result's ID is
:func:`result_id` of the source, the pattern and the request: the engine stamps it on
the result (and derives every fragment's ID from it), and the service stores and serves
the result under the same ID, before running anything.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from cleave.engine.model import SCHEMA_VERSION
from cleave.engine.options import FractureOptions
from cleave.errors import FractureError
from cleave_geometry.canonical import content_id

#: Version of the cutting pipeline; part of every result's identity. 2: the source is
#: cut in spatial order and faces in several loops are ear-clipped (other bytes than 1).
#: 3: compound collision shapes, the default scale covers the mesh, hollow shells.
#: 4: the shapes' skin scales about centroids summed in one pass (other last bits).
#: 5: a pattern loaded from its file knows its region planes as the generated one does.
#: 6: one result ID (``res_``) for the engine and the service; fragment IDs follow it.
#: 7: a fragment within one cell keeps one shape up to 20 % excess (was 10 %).
ENGINE_VERSION = 7

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class FractureRequest:
    """Where and how to fracture (everything but the mesh and the pattern).

    * ``impact`` — the impact point, mesh coordinates;
    * ``direction`` — into the object; ``None``: the inward normal nearest the impact;
    * ``radius`` — only cells within this distance of the impact break (``None``: all);
    * ``scale`` — the pattern's half-size in mesh units (``None``: covers the mesh);
    * ``seed`` — draws the pattern's spin about the impact axis;
    * ``options`` — output options (:class:`FractureOptions`).

    Vectors (any sequence or array of three numbers) become tuples of floats and every
    number is checked on construction (:class:`~cleave.errors.FractureError`), so equal
    requests have equal JSON.
    """

    impact: Sequence[float]
    direction: Sequence[float] | None = None
    radius: float | None = None
    scale: float | None = None
    seed: int = 0
    options: FractureOptions = field(default_factory=FractureOptions)

    def __post_init__(self) -> None:
        object.__setattr__(self, "impact", _vec3("impact", self.impact))
        if self.direction is not None:
            object.__setattr__(self, "direction", _vec3("direction", self.direction))
        for name in ("radius", "scale"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _positive(name, value))
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise FractureError(f"seed must be a non-negative integer, got {self.seed!r}")
        if not isinstance(self.options, FractureOptions):
            raise FractureError("options must be FractureOptions")

    def to_json(self) -> dict[str, Any]:
        """Canonical JSON (part of the result ID)."""
        return {
            "impact": list(self.impact),
            "direction": None if self.direction is None else list(self.direction),
            "radius": self.radius,
            "scale": self.scale,
            "seed": self.seed,
            "options": self.options.to_json(),
        }


def result_id(source_id: str, pattern_id: str, request: FractureRequest) -> str:
    """The ID of the result of fracturing ``source_id`` (a mesh or a fragment) with
    ``pattern_id`` as ``request`` says: ``res_`` and 32 hex digits of the SHA-256 of
    the canonical JSON of the four, the engine's versions included. Same request, same
    ID, same bytes."""
    key = {
        "source": source_id,
        "pattern": pattern_id,
        "request": request.to_json(),
        "engine": f"{ENGINE_VERSION}.{SCHEMA_VERSION}",
    }
    return content_id("res_", key)


def _vec3(name: str, value: object) -> Vec3:
    """Three finite floats (FractureError otherwise)."""
    items = list(value) if isinstance(value, list | tuple) else None
    if items is None:
        try:
            items = [float(x) for x in value]  # type: ignore[attr-defined]  # numpy arrays
        except (TypeError, ValueError):
            items = None
    if (
        items is None
        or len(items) != 3
        or not all(_is_number(x) and math.isfinite(float(x)) for x in items)
    ):
        raise FractureError(f"{name} must be three finite numbers, got {value!r}")
    return (float(items[0]), float(items[1]), float(items[2]))


def _positive(name: str, value: object) -> float:
    if not (_is_number(value) and math.isfinite(float(value)) and float(value) > 0):  # type: ignore[arg-type]
        raise FractureError(f"{name} must be a positive number, got {value!r}")
    return float(value)  # type: ignore[arg-type]


def _is_number(value: object) -> bool:
    """A real number that is not a boolean (numpy scalars included)."""
    import numbers

    return isinstance(value, numbers.Real) and not isinstance(value, bool)
