"""The swap lookup: the variant whose impact site is nearest to a reported impact.

Policy for far points (documented in the README): every finite point gets an answer —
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


def _unit(v: Any, what: str) -> FloatArray:
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise FractureError(f"{what} must be three finite numbers")
    return a


class VariantIndex:
    """Sites, normals and IDs of a variant set, ready for lookups."""

    def __init__(self, sites: FloatArray, normals: FloatArray, ids: list[str]) -> None:
        self.sites = np.ascontiguousarray(sites, dtype=np.float64).reshape(-1, 3)
        self.normals = np.ascontiguousarray(normals, dtype=np.float64).reshape(-1, 3)
        self.ids = list(ids)
        if not (len(self.sites) == len(self.normals) == len(self.ids) > 0):
            raise FractureError("a variant set needs as many sites, normals and IDs, at least one")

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
        p = _unit(point, "impact")
        d = self.sites - p
        dist2 = np.einsum("ij,ij->i", d, d)
        k = int(np.argmin(dist2))
        site = self.sites[k]
        normal = self.normals[k]
        rot = np.eye(3)
        if direction is not None:
            want = _unit(direction, "direction")
            norm = float(np.linalg.norm(want))
            if norm == 0.0:
                raise FractureError("direction must not be the zero vector")
            rot = _rotation_between(normal, want / norm)
        t = p - rot @ site
        m = np.eye(4)
        m[:3, :3] = rot
        m[:3, 3] = t
        return SwapAnswer(
            index=k,
            variant_id=self.ids[k],
            site=(float(site[0]), float(site[1]), float(site[2])),
            normal=(float(normal[0]), float(normal[1]), float(normal[2])),
            distance=math.sqrt(float(dist2[k])),
            transform=tuple(tuple(float(x) for x in row) for row in m),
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
