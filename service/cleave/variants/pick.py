"""The swap lookup: the variant whose impact site is nearest to a reported impact.

Policy for far points (documented in docs/api.md): every finite point gets an answer —
the nearest site by Euclidean distance (ties: the lowest index) and that distance — so
a game can decide itself whether a hit that far from every site should swap at all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cleave.errors import FractureError

FloatArray = NDArray[np.float64]
Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]

#: Above this many sites the nearest-site search runs in numpy (:meth:`VariantIndex._nearest`).
NUMPY_SITES = 32


@dataclass(frozen=True)
class SwapAnswer:
    """The chosen variant and how the reported impact relates to its site.

    ``transform`` (4x4, row-major) is the rigid motion taking the variant's impact frame
    (its site and inward normal) onto the reported one (point, and direction when
    given; otherwise rotation-free): useful to place impact effects, not to move the
    fragments, which already sit where the mesh is.
    """

    index: int
    variant_id: str
    site: tuple[float, float, float]
    normal: tuple[float, float, float]
    distance: float
    transform: tuple[tuple[float, ...], ...]

    def to_json(self) -> dict[str, Any]:
        """The answer as sent over HTTP and printed by ``cleave variants pick``."""
        return {
            "index": self.index,
            "variant_id": self.variant_id,
            "site": list(self.site),
            "normal": list(self.normal),
            "distance": self.distance,
            "transform": [list(r) for r in self.transform],
        }


def _vec3(v: Any, what: str) -> tuple[float, float, float]:
    try:
        x, y, z = (float(c) for c in v)
    except (TypeError, ValueError):
        raise FractureError(f"{what} must be three finite numbers") from None
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise FractureError(f"{what} must be three finite numbers")
    return (x, y, z)


class VariantIndex:
    """Sites, normals and IDs of a variant set, ready for lookups."""

    def __init__(self, sites: FloatArray, normals: FloatArray, ids: list[str]) -> None:
        self.sites = np.ascontiguousarray(sites, dtype=np.float64).reshape(-1, 3)
        self.normals = np.ascontiguousarray(normals, dtype=np.float64).reshape(-1, 3)
        self.ids = list(ids)
        if not (len(self.sites) == len(self.normals) == len(self.ids) > 0):
            raise FractureError("a variant set needs as many sites, normals and IDs, at least one")
        self._site_tuples = [(float(a), float(b), float(c)) for a, b, c in self.sites]
        self._normal_tuples = [(float(a), float(b), float(c)) for a, b, c in self.normals]

    def _nearest(self, p: Vec3) -> tuple[int, float]:
        """The nearest site's index (ties: the lowest) and squared distance. It runs on
        every hit a game reports: plain floats for a few sites (numpy's per-call overhead
        is more), numpy for more (16 sites: 9 µs a pick either way; 256: 66 µs in plain
        floats, 14 µs in numpy). Both sum ``dx*dx + dy*dy + dz*dz`` in that order, so they
        give the same bits."""
        px, py, pz = p
        if len(self._site_tuples) > NUMPY_SITES:
            d = self.sites - np.array(p)
            squared = (d * d).sum(axis=1)
            k = int(np.argmin(squared))
            return k, float(squared[k])
        best, best_d = 0, math.inf
        for k, (sx, sy, sz) in enumerate(self._site_tuples):
            dx, dy, dz = sx - px, sy - py, sz - pz
            d2 = dx * dx + dy * dy + dz * dz
            if d2 < best_d:
                best, best_d = k, d2
        return best, best_d

    @classmethod
    def from_manifest(cls, manifest: dict[str, Any]) -> VariantIndex:
        """Index the variants listed in a manifest (``VariantSet.to_json()``)."""
        rows = manifest["variants"]
        return cls(
            np.array([r["site"] for r in rows], dtype=np.float64),
            np.array([r["normal"] for r in rows], dtype=np.float64),
            [str(r["id"]) for r in rows],
        )

    def pick(self, point: Any, direction: Any | None = None) -> SwapAnswer:
        """The nearest variant to ``point``; ``direction`` only shapes ``transform``."""
        p = _vec3(point, "impact")
        best, best_d = self._nearest(p)
        site = self._site_tuples[best]
        normal = self._normal_tuples[best]
        rot: Mat3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
        if direction is not None:
            dx, dy, dz = _vec3(direction, "direction")
            norm = math.hypot(dx, dy, dz)
            if norm == 0.0:
                raise FractureError("direction must not be the zero vector")
            rot = _rotation_between(normal, (dx / norm, dy / norm, dz / norm))
        t = [p[i] - sum(rot[i][j] * site[j] for j in range(3)) for i in range(3)]
        return SwapAnswer(
            index=best,
            variant_id=self.ids[best],
            site=site,
            normal=normal,
            distance=math.sqrt(best_d),
            transform=(
                (*rot[0], t[0]),
                (*rot[1], t[1]),
                (*rot[2], t[2]),
                (0.0, 0.0, 0.0, 1.0),
            ),
        )


def _rotation_between(a: Vec3, b: Vec3) -> Mat3:
    """The smallest rotation taking unit vector ``a`` to unit vector ``b``: ``I + [v]x +
    [v]x² / (1 + a·b)`` with ``v = a × b`` (plain floats, as it runs on every hit that
    reports a direction); half a turn about an axis perpendicular to ``a`` when they are
    opposite."""
    ax, ay, az = a
    bx, by, bz = b
    c = ax * bx + ay * by + az * bz
    if c < -1.0 + 1e-12:
        ux, uy, uz = 0.0, az, -ay  # a × x̂, or a × ŷ when a is along x
        if math.hypot(uy, uz) < 1e-6:
            ux, uy, uz = -az, 0.0, ax
        n = math.hypot(ux, uy, uz)
        ux, uy, uz = ux / n, uy / n, uz / n
        return (
            (2.0 * ux * ux - 1.0, 2.0 * ux * uy, 2.0 * ux * uz),
            (2.0 * uy * ux, 2.0 * uy * uy - 1.0, 2.0 * uy * uz),
            (2.0 * uz * ux, 2.0 * uz * uy, 2.0 * uz * uz - 1.0),
        )
    vx, vy, vz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    k = 1.0 / (1.0 + c)
    vv = vx * vx + vy * vy + vz * vz  # [v]x² = v vᵀ - |v|² I
    return (
        (1.0 + k * (vx * vx - vv), -vz + k * vx * vy, vy + k * vx * vz),
        (vz + k * vy * vx, 1.0 + k * (vy * vy - vv), -vx + k * vy * vz),
        (-vy + k * vz * vx, vx + k * vz * vy, 1.0 + k * (vz * vz - vv)),
    )
