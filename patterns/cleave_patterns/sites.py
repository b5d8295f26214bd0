"""Site generators: where the Voronoi sites of each pattern kind go.

Each generator is a pure function of validated parameters, a seeded
``numpy.random.Generator`` and the region; it returns the sites in the pattern frame
(strictly inside the region) and, for ``anisotropic``, the linear map whose inverse
turns the pattern into an isotropic Voronoi problem. ``lloyd`` relaxes sites with the
cell computation itself (see :mod:`cleave_patterns.pattern`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from cleave_patterns.errors import PatternError
from cleave_patterns.region import Region

FloatArray = NDArray[np.float64]

#: Sites keep at least this distance inside the region boundary.
MARGIN = 1e-9

#: Random sites closer than this to an earlier one are drawn again: the geometry core
#: refuses near-coincident sites (1e-6 of the region radius), and such cells would be
#: slivers no game wants.
MIN_GAP = 4e-6


def _fill(
    count: int,
    draw: Callable[[int], FloatArray],
    gap: float = MIN_GAP,
    existing: FloatArray | None = None,
) -> FloatArray:
    """``count`` points from ``draw(m)`` (candidates already inside the region), each at
    least ``gap`` from every other one and from ``existing``; deterministic."""
    base = np.empty((0, 3)) if existing is None else existing
    kept = np.empty((0, 3))
    while len(kept) < count:
        cand = draw(2 * (count - len(kept)) + 8)
        pool = np.vstack([base, kept, cand])
        first_new = len(base) + len(kept)
        bad = np.zeros(len(cand), dtype=bool)
        pairs = cKDTree(pool).query_pairs(gap, output_type="ndarray")
        later = np.max(pairs, axis=1) if len(pairs) else np.zeros(0, dtype=np.int64)
        bad[later[later >= first_new] - first_new] = True
        kept = np.vstack([kept, cand[~bad]])
    return kept[:count]


@dataclass(frozen=True, eq=False)
class SiteLayout:
    """Generated sites; ``metric`` (3x3) is set for anisotropic kinds."""

    sites: FloatArray
    metric: FloatArray | None = None


def uniform(
    cells: int, rng: np.random.Generator, region: Region, gap: float = MIN_GAP
) -> SiteLayout:
    """``cells`` sites uniform in the region."""
    return SiteLayout(_fill(cells, lambda m: region.sample(rng, m), gap))


def clustered(
    cells: int, rng: np.random.Generator, region: Region, params: dict[str, Any]
) -> SiteLayout:
    """Sites crowded at the origin: distance ``u**bias``, optionally in clusters."""
    bias = float(params["bias"])
    clusters = int(params["clusters"])
    if clusters == 0:
        return SiteLayout(_biased(rng, region, cells, bias))
    centres = _biased(rng, region, clusters, bias)
    counts = np.full(clusters, cells // clusters)
    counts[: cells % clusters] += 1
    radius = float(params["cluster_radius"])
    sites = np.empty((0, 3))
    for centre, count in zip(centres, counts, strict=True):

        def draw(m: int, centre: FloatArray = centre) -> FloatArray:
            cand = centre + _in_ball(rng, m) * radius
            return np.asarray(cand[region.contains(cand, MARGIN)])

        sites = np.vstack([sites, _fill(int(count), draw, existing=sites)])
    return SiteLayout(sites)


def _biased(rng: np.random.Generator, region: Region, count: int, bias: float) -> FloatArray:
    def draw(m: int) -> FloatArray:
        pts = _on_sphere(rng, m) * (rng.random(m) ** bias)[:, None]
        return np.asarray(pts[region.contains(pts, MARGIN)])

    return _fill(count, draw)


def _on_sphere(rng: np.random.Generator, count: int) -> FloatArray:
    v = rng.normal(size=(count, 3))
    norm = np.linalg.norm(v, axis=1)
    norm[norm == 0] = 1.0
    return np.asarray(v / norm[:, None])


def _in_ball(rng: np.random.Generator, count: int) -> FloatArray:
    return _on_sphere(rng, count) * (rng.random(count) ** (1.0 / 3.0))[:, None]


def radial(
    cells: int, rng: np.random.Generator, region: Region, params: dict[str, Any]
) -> SiteLayout:
    """Glass: rings of ``sectors`` sites around the z axis, ring widths growing geometrically.

    Ring ``k`` spans ``[r_k, r_{k+1}]`` with ``r_0 = 0`` and width ``first_ring *
    ring_scale**k``; its sites sit at the ring's middle radius and the sectors' middle
    angles, offset by ``jitter`` times a ring width / sector angle. The last ring holds
    what is left (evenly spaced). If the rings would leave the region, all radii shrink
    by slowing the growth (and, if even equal widths do not fit, narrowing the first
    ring) so that the last ring ends at the region boundary. With ``layers > 1`` the
    same layout repeats at evenly spaced depths (z), each layer with its own jitter.
    """
    sectors = int(params["sectors"])
    first = float(params["first_ring"])
    scale = float(params["ring_scale"])
    jitter = float(params["jitter"])
    layers = min(int(params["layers"]), cells)
    per_layer = np.full(layers, cells // layers)
    per_layer[: cells % layers] += 1
    inr = region.inradius
    out = []
    for layer, count in enumerate(per_layer):
        z = inr * (-1.0 + (2.0 * layer + 1.0) / layers) * 0.98 if layers > 1 else 0.0
        limit = 0.98 * math.sqrt(max(inr * inr - z * z, 0.0))
        rings = -(-int(count) // sectors)
        widths = _ring_widths(rings, first, scale, limit / (1.0 + 0.5 * jitter))
        edges = np.concatenate([[0.0], np.cumsum(widths)])
        mids = 0.5 * (edges[:-1] + edges[1:])
        pts = []
        for k in range(rings):
            m = sectors if k < rings - 1 else int(count) - sectors * (rings - 1)
            step = 2.0 * math.pi / m
            ang = (np.arange(m) + 0.5 + jitter * (rng.random(m) - 0.5)) * step
            rad = mids[k] + jitter * widths[k] * (rng.random(m) - 0.5)
            zz = np.full(m, z)
            if layers > 1:
                zz += jitter * (inr / layers) * (rng.random(m) - 0.5) * 0.9
            pts.append(np.column_stack([rad * np.cos(ang), rad * np.sin(ang), zz]))
        out.append(np.vstack(pts))
    return SiteLayout(np.vstack(out))


def _ring_widths(rings: int, first: float, scale: float, limit: float) -> FloatArray:
    """Widths ``first * s**k`` (k < rings) with ``s <= scale`` chosen so they sum to <= limit."""

    def total(s: float) -> float:
        return first * rings if s == 1.0 else first * (s**rings - 1.0) / (s - 1.0)

    if rings * math.log(max(scale, 1.0 + 1e-12)) < 700 and total(scale) <= limit:
        return np.asarray(first * scale ** np.arange(rings))
    if total(1.0) >= limit:
        return np.full(rings, limit / rings)
    lo, hi = 1.0, scale
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if rings * math.log(mid) < 700 and total(mid) <= limit:
            lo = mid
        else:
            hi = mid
    return np.asarray(first * lo ** np.arange(rings))


def anisotropic(
    cells: int, rng: np.random.Generator, region: Region, params: dict[str, Any]
) -> SiteLayout:
    """Uniform sites, with cells measured in the metric ``R·diag(scale)``."""
    metric = stretch_matrix(params)
    # Distances shrink by up to the stretch's condition number in the isotropic frame.
    gap = MIN_GAP * float(np.linalg.cond(metric))
    return SiteLayout(uniform(cells, rng, region, gap).sites, metric=metric)


def stretch_matrix(params: dict[str, Any]) -> FloatArray:
    """``R·diag(scale)`` with ``R = Rz·Ry·Rx`` from ``rotation`` (degrees)."""
    sx, sy, sz = (float(v) for v in params["scale"])
    ax, ay, az = (math.radians(float(v)) for v in params["rotation"])
    rx = np.array([[1, 0, 0], [0, math.cos(ax), -math.sin(ax)], [0, math.sin(ax), math.cos(ax)]])
    ry = np.array([[math.cos(ay), 0, math.sin(ay)], [0, 1, 0], [-math.sin(ay), 0, math.cos(ay)]])
    rz = np.array([[math.cos(az), -math.sin(az), 0], [math.sin(az), math.cos(az), 0], [0, 0, 1]])
    return np.asarray(rz @ ry @ rx @ np.diag([sx, sy, sz]))


def grid(
    cells: int, rng: np.random.Generator, region: Region, params: dict[str, Any]
) -> SiteLayout:
    """A regular ``dims`` grid over ``[-1, 1]^3`` with jitter; ``stagger`` makes masonry."""
    if region.kind != "cube":
        raise PatternError("kind 'grid' needs the cube region (its bricks tile the cube)")
    nx, ny, nz = (int(v) for v in params["dims"])
    jitter = float(params["jitter"])
    h = np.array([2.0 / nx, 2.0 / ny, 2.0 / nz])
    iz, iy, ix = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
    idx = np.column_stack([ix.ravel(), iy.ravel(), iz.ravel()]).astype(np.float64)
    centre = -1.0 + (idx + 0.5) * h
    if params["stagger"] and nx > 1:
        odd = ((idx[:, 1] + idx[:, 2]) % 2 == 1).astype(np.float64)
        centre[:, 0] += (odd - 0.5) * 0.5 * h[0]
    offs = (rng.random(centre.shape) - 0.5) * jitter * h
    return SiteLayout(np.clip(centre + offs, -1.0 + 1e-6, 1.0 - 1e-6))


def points(region: Region, params: dict[str, Any]) -> SiteLayout:
    """The user's sites, checked to lie strictly inside the region."""
    pts = np.asarray(params["points"], dtype=np.float64).reshape(-1, 3)
    inside = region.contains(pts, MARGIN)
    if not np.all(inside):
        i = int(np.flatnonzero(~inside)[0])
        raise PatternError(
            f"point {i} {pts[i].tolist()} is not strictly inside the {region.kind} region"
        )
    return SiteLayout(pts)
