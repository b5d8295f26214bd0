"""Alignment: the pattern frame mapped into the mesh frame for one request.

A pattern point ``p`` (origin = impact, ``+z`` = impact direction into the object, region
``[-1, 1]^3``) lands at ``origin + scale * rotation @ p`` in mesh coordinates, where

* ``origin`` is the impact point;
* ``rotation``'s third column is the impact direction (given, or else the inward normal
  of the surface nearest the impact point), its first column a fixed perpendicular
  (the world axis least aligned with the direction, orthogonalised) turned about the
  axis by the *spin* ``2π·u``, ``u`` drawn from ``numpy.random.PCG64(seed)``;
* ``scale`` is the pattern half-size in mesh units (default: the least scale at which the
  aligned region contains the whole mesh, so a full fracture leaves no straight seam
  where the pattern would end; an explicit scale may make the pattern smaller).

The same (mesh, impact, direction, scale, seed) always gives the same transform.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cleave.engine.placement._align_kernel import squared_distances, triangle_distances
from cleave.errors import FractureError
from cleave.prep.model import SurfaceMesh

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Alignment:
    """A similarity transform pattern frame → mesh frame (``x = origin + scale·R·p``)."""

    origin: FloatArray
    rotation: FloatArray
    scale: float
    spin: float

    @property
    def direction(self) -> FloatArray:
        """The impact direction (unit, into the object) in mesh coordinates."""
        return np.asarray(self.rotation[:, 2])

    def to_mesh(self, points: FloatArray) -> FloatArray:
        """Pattern-frame points (n, 3) in mesh coordinates."""
        return np.asarray(self.origin + self.scale * (np.asarray(points) @ self.rotation.T))

    def normals_to_mesh(self, normals: FloatArray) -> FloatArray:
        """Pattern-frame unit normals (n, 3) in mesh coordinates (rotation only)."""
        return np.asarray(np.asarray(normals) @ self.rotation.T)

    def to_json(self) -> dict[str, object]:
        """The transform as plain JSON."""
        return {
            "origin": [float(x) for x in self.origin],
            "direction": [float(x) for x in self.direction],
            "rotation": [[float(x) for x in row] for row in self.rotation],
            "scale": float(self.scale),
            "spin": float(self.spin),
        }


def _vec3(value: object, what: str) -> FloatArray:
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise FractureError(f"{what} must be three numbers") from exc
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise FractureError(f"{what} must be three finite numbers")
    return arr


def default_scale(surface: SurfaceMesh) -> float:
    """Half the largest extent of the mesh's bounding box (when no region is known)."""
    ext = surface.positions.max(axis=0) - surface.positions.min(axis=0)
    return float(0.5 * np.max(ext))


@dataclass(frozen=True, eq=False)
class Cover:
    """What the default scale must cover: points whose convex hull holds the mesh, and
    the pattern region ``{p : normals · p <= offsets}`` (pattern frame, origin inside)."""

    points: FloatArray
    normals: FloatArray
    offsets: FloatArray


def covering_scale(cover: Cover, origin: FloatArray, rotation: FloatArray) -> float:
    """The least scale at which the region, placed at ``origin`` with ``rotation``,
    contains every point of ``cover`` (the region's gauge of the farthest point), with a
    margin of one part in a million."""
    local = (np.asarray(cover.points, dtype=np.float64) - origin) @ rotation
    gauge = float(np.max(local @ cover.normals.T / cover.offsets)) if len(local) else 0.0
    if not (math.isfinite(gauge) and gauge > 0):
        raise FractureError("the mesh has no extent around the impact point")
    return gauge * (1.0 + 1e-6)


_CENTROIDS: weakref.WeakKeyDictionary[SurfaceMesh, FloatArray] = weakref.WeakKeyDictionary()


def _centroids(surface: SurfaceMesh) -> FloatArray:
    """The triangles' centroids (cached per surface object: a request's impact needs
    them, the surface never changes)."""
    cent = _CENTROIDS.get(surface)
    if cent is None:
        cent = np.ascontiguousarray(surface.positions[surface.triangles].mean(axis=1))
        _CENTROIDS[surface] = cent
    return cent


def inward_normal(surface: SurfaceMesh, point: FloatArray) -> FloatArray:
    """Unit inward normal of the triangle nearest ``point`` (exact point-triangle distance
    over the 64 triangles with the nearest centroids)."""
    cent = _centroids(surface)
    d2 = squared_distances(cent, np.ascontiguousarray(point, dtype=np.float64))
    k = min(64, len(d2))
    near = np.argpartition(d2, k - 1)[:k] if k < len(d2) else np.arange(len(d2))
    near = np.sort(near)
    tri = np.ascontiguousarray(surface.positions[surface.triangles[near]], dtype=np.float64)
    a, b, c = tri[_nearest(point, tri)]
    n = np.cross(b - a, c - a)
    length = float(np.linalg.norm(n))
    if length == 0.0:
        raise FractureError("the surface at the impact point is degenerate; pass a direction")
    return np.asarray(-n / length)


def _nearest(point: FloatArray, tri: FloatArray) -> int:
    """The first of the triangles ``tri`` nearest ``point``. The compiled distances pick
    the candidates within a rounding margin; the exact choice among them (a vertex or an
    edge the impact lies on is shared) is the reference distance's, in index order."""
    p = np.ascontiguousarray(point, dtype=np.float64)
    fast = triangle_distances(p, tri)
    margin = 1e-9 * (float(np.max(np.abs(tri))) + float(np.max(np.abs(p))))
    near = np.flatnonzero(fast <= float(np.min(fast)) + margin)
    if len(near) == 1:
        return int(near[0])
    dist = [_point_triangle_distance(point, tri[i]) for i in near.tolist()]
    return int(near[int(np.argmin(dist))])


def _point_triangle_distance(p: FloatArray, t: FloatArray) -> float:
    """Distance from ``p`` to the triangle ``t`` (Ericson's closest-point regions)."""
    a, b, c = t
    ab, ac = b - a, c - a
    ap, bp, cp = p - a, p - b, p - c
    d = (ab @ ap, ac @ ap, ab @ bp, ac @ bp, ab @ cp, ac @ cp)
    corner = _nearest_corner(d, ap, bp, cp)
    if corner is not None:
        return corner
    return float(np.linalg.norm(p - _nearest_edge_or_face(a, b, c, d)))


def _nearest_corner(
    d: tuple[float, ...], ap: FloatArray, bp: FloatArray, cp: FloatArray
) -> float | None:
    """The distance to the corner whose Voronoi region holds the point, if one does."""
    d1, d2, d3, d4, d5, d6 = d
    if d1 <= 0 and d2 <= 0:
        return float(np.linalg.norm(ap))
    if d3 >= 0 and d4 <= d3:
        return float(np.linalg.norm(bp))
    if d6 >= 0 and d5 <= d6:
        return float(np.linalg.norm(cp))
    return None


def _nearest_edge_or_face(
    a: FloatArray, b: FloatArray, c: FloatArray, d: tuple[float, ...]
) -> FloatArray:
    """The closest point on an edge (if the point is in its region) or on the face."""
    d1, d2, d3, d4, d5, d6 = d
    ab, ac = b - a, c - a
    vc = d1 * d4 - d3 * d2
    if vc <= 0 and d1 >= 0 and d3 <= 0:
        return np.asarray(a + d1 / (d1 - d3) * ab)
    vb = d5 * d2 - d1 * d6
    if vb <= 0 and d2 >= 0 and d6 <= 0:
        return np.asarray(a + d2 / (d2 - d6) * ac)
    va = d3 * d6 - d5 * d4
    if va <= 0 and (d4 - d3) >= 0 and (d5 - d6) >= 0:
        return np.asarray(b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b))
    denom = 1.0 / (va + vb + vc)
    return np.asarray(a + ab * (vb * denom) + ac * (vc * denom))


def spin_angle(seed: int) -> float:
    """The spin about the impact axis for ``seed`` (radians in [0, 2π))."""
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([int(seed), 0x5B1])))
    return float(2.0 * math.pi * rng.random())


def align(
    surface: SurfaceMesh,
    impact: object,
    direction: object | None = None,
    scale: float | None = None,
    seed: int = 0,
    cover: Cover | None = None,
) -> Alignment:
    """The pattern → mesh transform for one request (see the module docs); ``cover``
    sets the default scale (without it: :func:`default_scale`)."""
    origin = _vec3(impact, "impact")
    if direction is None:
        z = inward_normal(surface, origin)
    else:
        d = _vec3(direction, "direction")
        length = float(np.linalg.norm(d))
        if length == 0.0:
            raise FractureError("direction must not be the zero vector")
        z = d / length
    if scale is not None and not (
        isinstance(scale, int | float) and math.isfinite(scale) and scale > 0
    ):
        raise FractureError(f"scale must be a positive finite number, got {scale!r}")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise FractureError(f"seed must be a non-negative integer, got {seed!r}")
    axis = np.zeros(3)
    axis[int(np.argmin(np.abs(z)))] = 1.0
    x0 = axis - (axis @ z) * z
    x0 /= np.linalg.norm(x0)
    y0 = np.cross(z, x0)
    angle = spin_angle(seed)
    ca, sa = math.cos(angle), math.sin(angle)
    x = ca * x0 + sa * y0
    y = np.cross(z, x)
    rot = np.column_stack([x, y, z])
    if scale is None:
        scale = default_scale(surface) if cover is None else covering_scale(cover, origin, rot)
    return Alignment(origin=origin, rotation=rot, scale=float(scale), spin=angle)
