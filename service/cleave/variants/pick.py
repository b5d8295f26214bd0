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
        # Plain floats: for at most 256 sites this beats numpy's per-call overhead, and it
        # runs on every hit a game reports.
        px, py, pz = p
        best = 0
        best_d = math.inf
        for k, (sx, sy, sz) in enumerate(self._site_tuples):
            d = (sx - px) ** 2 + (sy - py) ** 2 + (sz - pz) ** 2
            if d < best_d:
                best, best_d = k, d
        site = self._site_tuples[best]
        normal = self._normal_tuples[best]
        if direction is None:
            rot = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
        else:
            want = np.asarray(_vec3(direction, "direction"))
            norm = float(np.linalg.norm(want))
            if norm == 0.0:
                raise FractureError("direction must not be the zero vector")
            r = _rotation_between(np.asarray(normal), want / norm)
            rot = tuple(tuple(float(x) for x in row) for row in r)  # type: ignore[assignment]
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


def _rotation_between(a: FloatArray, b: FloatArray) -> FloatArray:
    """The smallest rotation taking unit vector ``a`` to unit vector ``b``."""
    v = np.cross(a, b)
    c = float(np.dot(a, b))
    if c < -1.0 + 1e-12:  # opposite: half a turn about any axis perpendicular to a
        axis = np.cross(a, [1.0, 0.0, 0.0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(a, [0.0, 1.0, 0.0])
        axis /= np.linalg.norm(axis)
        return np.asarray(2.0 * np.outer(axis, axis) - np.eye(3))
    vx = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.asarray(np.eye(3) + vx + vx @ vx / (1.0 + c))
