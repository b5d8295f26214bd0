"""Request options of a fracture (everything but the mesh, the pattern and the impact)."""

from __future__ import annotations

import base64
import binascii
import math
import re
from dataclasses import dataclass, field, fields

from cleave.errors import CleaveError, FractureError
from cleave.prep.materials import Image, InteriorStyle, read_image

#: Largest interior texture a request may carry (decoded bytes).
MAX_INTERIOR_TEXTURE_BYTES = 4 * 1024 * 1024
_NAME = re.compile(r"^[^\x00-\x1f\x7f]{1,100}$")


@dataclass(frozen=True)
class FractureOptions:
    """Tunable parameters of a fracture; every field has a sensible default.

    * ``density`` — mass per unit volume (mesh units);
    * ``min_volume`` — islands below this fraction of the source volume are merged into
      the neighbouring fragment they touch most (never dropped);
    * ``interior_uv_scale`` — mesh units per UV unit of the planar-projected UVs of cut
      faces (NVIDIA Blast style);
    * ``hull_vertices`` — vertex budget of every collision shape (4..255);
    * ``max_hulls`` — most convex collision shapes per fragment (1..256): a fragment's
      shapes are its cell ∩ the source's convex pieces; more than this and neighbouring
      shapes merge, cheapest first;
    * ``speed`` — initial speed (mesh units/s) of a fragment at the impact point;
      ``falloff`` — distance (mesh units; default: the pattern scale) at which it halves
      (``w = 1 / (1 + (d / falloff)^2)``); ``spread`` — 0: every fragment moves along the
      impact direction, 1: radially away from the impact; ``spin`` — factor on the
      angular velocity of the impulse's moment about the centre of mass;
    * ``kernel`` — ``"auto"`` (fast kernel, verified, else manifold3d) or ``"manifold"``;
    * ``interior_name``, ``interior_colour`` (RGBA, linear, 0..1; three numbers: opaque),
      ``interior_texture`` (a base64 PNG or JPEG, mapped by the cut faces' planar UVs) —
      the cut faces' material in the output; each unset one is the mesh's (its source
      material named ``cleave:interior``), else the default brown. The texture enters
      the request's identity by its SHA-256;
    * ``compact`` — GLBs quantized and meshopt-compressed
      (:mod:`cleave.engine.output.compact`); in the identity only when set.
    """

    density: float = 1000.0
    min_volume: float = 1e-5
    interior_uv_scale: float = 1.0
    hull_vertices: int = 64
    max_hulls: int = 128
    speed: float = 5.0
    falloff: float | None = None
    spread: float = 0.5
    spin: float = 1.0
    kernel: str = "auto"
    interior_name: str | None = None
    interior_colour: tuple[float, ...] | None = None
    interior_texture: str | None = None
    compact: bool = False
    _texture: Image | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        self._check_interior()
        self._check_numbers()
        self._check_counts()
        if not isinstance(self.compact, bool):
            raise FractureError(f"compact must be true or false, got {self.compact!r}")
        if self.kernel not in ("auto", "manifold"):
            raise FractureError(f"kernel must be 'auto' or 'manifold', got {self.kernel!r}")

    def _check_numbers(self) -> None:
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

    def _check_counts(self) -> None:
        if not isinstance(self.hull_vertices, int) or not 4 <= self.hull_vertices <= 255:
            raise FractureError(f"hull_vertices must be 4..255, got {self.hull_vertices!r}")
        if (
            not isinstance(self.max_hulls, int)
            or isinstance(self.max_hulls, bool)
            or not 1 <= self.max_hulls <= 256
        ):
            raise FractureError(f"max_hulls must be 1..256, got {self.max_hulls!r}")

    def _check_interior(self) -> None:
        name = self.interior_name
        if name is not None and not (isinstance(name, str) and _NAME.match(name)):
            raise FractureError("interior_name must be 1..100 characters without control codes")
        colour = self.interior_colour
        if colour is not None:
            values = tuple(colour) if isinstance(colour, list | tuple) else ()
            if len(values) == 3:
                values = (*values, 1.0)
            if len(values) != 4 or not all(
                isinstance(v, int | float) and math.isfinite(v) and 0 <= v <= 1 for v in values
            ):
                raise FractureError("interior_colour must be 3 or 4 numbers in [0, 1] (RGB[A])")
            object.__setattr__(self, "interior_colour", tuple(float(v) for v in values))
        if self.interior_texture is not None:
            object.__setattr__(self, "_texture", _texture(self.interior_texture))

    def interior_style(self) -> InteriorStyle | None:
        """The request's styling of the cut faces, ``None`` when it sets none."""
        if self.interior_name is None and self.interior_colour is None and self._texture is None:
            return None
        colour = self.interior_colour
        rgba = None if colour is None else (colour[0], colour[1], colour[2], colour[3])
        return InteriorStyle(self.interior_name, rgba, self._texture)

    def to_json(self) -> dict[str, object]:
        """The options as plain JSON (part of the result's identity; the interior texture
        by its SHA-256)."""
        out: dict[str, object] = {f.name: getattr(self, f.name) for f in fields(self) if f.init}
        if self._texture is not None:
            out["interior_texture"] = "sha256:" + self._texture.sha256
        if self.interior_colour is not None:
            out["interior_colour"] = list(self.interior_colour)
        if not self.compact:  # the standard output's identity is as before the option
            del out["compact"]
        return out


def _texture(text: object) -> Image:
    """The validated image of a base64 interior texture (FractureError if it is not one)."""
    if not isinstance(text, str):
        raise FractureError("interior_texture must be a base64 string of a PNG or JPEG")
    if len(text) > 4 * (MAX_INTERIOR_TEXTURE_BYTES // 3 + 1):
        raise FractureError(
            f"interior_texture is over the limit of {MAX_INTERIOR_TEXTURE_BYTES} bytes"
        )
    try:
        data = base64.b64decode(text, validate=True)
    except (binascii.Error, ValueError):
        raise FractureError("interior_texture is not valid base64") from None
    try:
        return read_image(data, "interior_texture", MAX_INTERIOR_TEXTURE_BYTES)
    except CleaveError as exc:
        raise FractureError(str(exc)) from None
