"""Impact sites spread over a surface: farthest-point sampling of area-weighted samples."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cleave.errors import FractureError
from cleave.prep.model import SurfaceMesh

FloatArray = NDArray[np.float64]

#: Candidate samples per requested site (at least ``MIN_CANDIDATES`` in all).
CANDIDATES_PER_SITE = 64
MIN_CANDIDATES = 4096


def surface_sites(surface: SurfaceMesh, count: int, seed: int) -> tuple[FloatArray, FloatArray]:
    """``count`` sites on the visible surface, spread by farthest-point sampling, and the
    inward unit normal at each (the impact direction). Deterministic for a seed.

    Candidates are drawn uniformly by area on the triangles that are part of the
    visible surface (repair-added fill is skipped when any visible surface remains);
    the first site is the candidate farthest from the surface centroid, each next one
    the candidate farthest from all chosen so far.
    """
    if not 1 <= count <= 256:
        raise FractureError(f"variant count must be between 1 and 256, got {count}")
    pos = surface.positions
    tris = surface.triangles
    visible = ~surface.generated
    if np.any(visible):
        tris = tris[visible]
    corners = pos[tris]
    cross = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    areas = 0.5 * np.linalg.norm(cross, axis=1)
    total = float(areas.sum())
    if not total > 0:
        raise FractureError("the mesh has no surface area to place impact sites on")
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed)))
    m = max(MIN_CANDIDATES, CANDIDATES_PER_SITE * count)
    which = np.searchsorted(np.cumsum(areas) / total, rng.random(m), side="right")
    which = np.minimum(which, len(areas) - 1)
    u, v = rng.random(m), rng.random(m)
    flip = u + v > 1.0
    u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
    c = corners[which]
    points = c[:, 0] + u[:, None] * (c[:, 1] - c[:, 0]) + v[:, None] * (c[:, 2] - c[:, 0])
    normals = -cross[which] / np.maximum(2.0 * areas[which], 1e-300)[:, None]  # inward
    chosen = np.empty(count, dtype=np.int64)
    centre = (areas[:, None] * corners.mean(axis=1)).sum(axis=0) / total
    chosen[0] = int(np.argmax(np.einsum("ij,ij->i", points - centre, points - centre)))
    dist = np.einsum("ij,ij->i", points - points[chosen[0]], points - points[chosen[0]])
    for k in range(1, count):
        chosen[k] = int(np.argmax(dist))
        d = points - points[chosen[k]]
        np.minimum(dist, np.einsum("ij,ij->i", d, d), out=dist)
    return np.ascontiguousarray(points[chosen]), np.ascontiguousarray(normals[chosen])
