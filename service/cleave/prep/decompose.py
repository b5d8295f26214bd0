"""Convex decomposition by recursive splitting, then merging: every hull contains its
piece, so the hulls cover the volume exactly (coverage 100 % up to floating point).

A piece (a closed manifold3d ``Manifold``) is accepted when its convex hull exceeds its
volume by at most ``tolerance`` (relative); otherwise it is cut by the best of nine
axis-aligned planes (through its centroid, and at 30 % and 70 % of its box, on each
axis: the one whose two halves' hulls are smallest, scored without booleans), and each
half is split into its connected components. Neighbouring hulls are then merged,
cheapest first, while a merge adds at most ``merge_tolerance`` of the mesh
volume. Hulls over the vertex budget are replaced by the intersection of at most
``(max_vertices + 4) // 2`` of their own support half-spaces (normals clustered from the
hull's faces, pushed out to the support values), a polytope that still contains the
piece and has at most ``max_vertices`` vertices.
"""

from __future__ import annotations

import heapq
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cleave.prep.model import ConvexPiece
from cleave.prep.nesting import cavities, solid_parts

#: Called with the fraction of the work done, 0.0 … 1.0.
ProgressCallback = Callable[[float], None]


@dataclass(frozen=True)
class DecomposeParams:
    """Decomposition settings: vertex budget per hull, accepted concavity, piece cap.

    ``max_pieces`` is a hard cap unless the mesh itself has more connected parts (each
    part gets at least one hull); pieces below ``min_fraction`` of the volume are not
    split further. ``merge_tolerance`` > 0 then merges neighbouring pieces, cheapest
    first, while a merge adds at most that fraction of the mesh volume to the hulls:
    fewer hulls for a little more excess.
    """

    max_vertices: int = 64
    tolerance: float = 0.02
    max_pieces: int = 96
    min_fraction: float = 2e-4
    merge_tolerance: float = 0.001

    def to_json(self) -> dict[str, Any]:
        """The parameters as JSON (part of the prepared-mesh ID)."""
        return {
            "max_vertices": self.max_vertices,
            "tolerance": self.tolerance,
            "max_pieces": self.max_pieces,
            "min_fraction": self.min_fraction,
            "merge_tolerance": self.merge_tolerance,
        }


def decompose(
    manifold: Any, params: DecomposeParams, progress: ProgressCallback | None = None
) -> tuple[tuple[ConvexPiece, ...], dict[str, Any]]:
    """Convex pieces covering ``manifold`` and the report (pieces, coverage, excess, seconds)."""
    start = time.perf_counter()
    total = float(manifold.volume())
    done = _split(manifold, params, total, progress)
    if not done:  # only degenerate components: one hull of everything
        done.append((manifold, manifold.hull()))
    chosen = [h for _, h in done]
    if params.merge_tolerance > 0:
        chosen = merge_hulls(chosen, params.merge_tolerance * total)
    if progress is not None:
        progress(0.9)
    pieces = [_budget(h, params.max_vertices) for h in chosen]
    pieces.sort(key=lambda c: tuple(np.round(c.vertices.mean(axis=0), 12)))
    report = _report(manifold, pieces, total, start)
    if progress is not None:
        progress(1.0)
    return tuple(pieces), report


def _split(
    manifold: Any, params: DecomposeParams, total: float, progress: ProgressCallback | None
) -> list[tuple[Any, Any]]:
    """The pieces of ``manifold``, each with its hull: the most wasteful hull's piece is
    split first, until every hull is within ``tolerance`` or the piece cap is reached.
    Reports progress up to 0.8."""
    heap: list[tuple[float, int, Any, Any]] = []
    counter = 0
    done: list[Any] = []

    def push(piece: Any) -> None:
        nonlocal counter
        vol = float(piece.volume())
        if vol <= 0:
            return
        hull = piece.hull()
        waste = float(hull.volume()) - vol
        counter += 1
        if waste <= params.tolerance * vol or vol < params.min_fraction * total:
            done.append((piece, hull))
        else:
            heapq.heappush(heap, (-waste, counter, piece, hull))

    for comp in solid_parts(manifold):
        push(comp)
    reported = 0.0
    initial = max(sum(-w for w, *_ in heap), 1e-300)
    while heap and len(heap) + len(done) < params.max_pieces:
        _, _, piece, hull = heapq.heappop(heap)
        parts = [comp for half in _best_split(piece) for comp in solid_parts(half)]
        if len(heap) + len(done) + len(parts) > params.max_pieces:
            done.append((piece, hull))  # splitting would break the piece cap
        else:
            for comp in parts:
                push(comp)
        if progress is not None:
            waste = sum(-w for w, *_ in heap)
            count = (len(heap) + len(done)) / params.max_pieces
            reported = max(reported, min(0.8, 0.8 * max(count, 1.0 - waste / initial)))
            progress(reported)
    done.extend((p, h) for _, _, p, h in heap)
    return done


def _report(manifold: Any, pieces: list[ConvexPiece], total: float, start: float) -> dict[str, Any]:
    """How well the hulls of ``pieces`` cover ``manifold`` (and its cavities)."""
    import manifold3d

    hulls = [manifold3d.Manifold.hull_points(c.vertices) for c in pieces]
    union = manifold3d.Manifold.batch_boolean(hulls, manifold3d.OpType.Add)
    inside = float((union ^ manifold).volume())
    n_cavities, space = cavities(manifold)
    return {
        "method": "recursive plane splitting, hull merging, convex hulls (manifold3d)",
        "pieces": len(pieces),
        "max_piece_vertices": max(len(c.vertices) for c in pieces),
        "coverage": inside / total,
        "excess": (float(union.volume()) - inside) / total,
        "cavities": n_cavities,
        "cavity_covered": None
        if space is None
        else float((union ^ space).volume()) / float(space.volume()),
        "seconds": round(time.perf_counter() - start, 3),
    }


def merge_hulls(hulls: list[Any], max_added: float) -> list[Any]:
    """Greedily merge hulls with touching boxes while a merge adds at most ``max_added``.

    The cost of merging a and b is ``vol(hull(a ∪ b)) - vol(a) - vol(b)``; the cheapest
    pair is merged first and the merged hull's costs to its neighbours are recomputed.
    """
    import manifold3d

    hull_points = manifold3d.Manifold.hull_points
    verts = [np.asarray(h.to_mesh64().vert_properties, dtype=np.float64)[:, :3] for h in hulls]
    vols = [float(h.volume()) for h in hulls]
    boxes = [np.stack([v.min(axis=0), v.max(axis=0)]) for v in verts]
    items: list[Any] = list(hulls)
    alive = set(range(len(hulls)))
    heap: list[tuple[float, int, int, Any]] = []
    pad = 1e-9 * max(float(np.ptp(np.concatenate(verts), axis=0).max()), 1e-300)

    def consider(i: int, others: list[int]) -> None:
        for j in others:
            if np.any(boxes[i][0] > boxes[j][1] + pad) or np.any(boxes[j][0] > boxes[i][1] + pad):
                continue
            merged = hull_points(np.concatenate([verts[i], verts[j]]))
            cost = float(merged.volume()) - vols[i] - vols[j]
            if cost <= max_added:
                heapq.heappush(heap, (cost, min(i, j), max(i, j), merged))

    for i in range(len(hulls)):
        consider(i, list(range(i + 1, len(hulls))))
    while heap:
        _cost, i, j, merged = heapq.heappop(heap)
        if i not in alive or j not in alive:
            continue
        alive -= {i, j}
        k = len(items)
        items.append(merged)
        verts.append(np.asarray(merged.to_mesh64().vert_properties, dtype=np.float64)[:, :3])
        vols.append(float(merged.volume()))
        boxes.append(np.stack([verts[k].min(axis=0), verts[k].max(axis=0)]))
        consider(k, sorted(alive))
        alive.add(k)
    return [items[k] for k in sorted(alive)]


#: Candidate cut positions along each axis: the centroid (0.5) and these fractions of
#: the bounding box.
CUT_FRACTIONS = (0.3, 0.5, 0.7)


def _best_split(piece: Any) -> tuple[Any, Any]:
    """Cut ``piece`` by the axis-aligned plane that leaves the smallest hulls.

    Candidates: on each axis, the plane through the centroid and planes at 30 % and
    70 % of the bounding box. Each candidate is scored without a boolean: the hull of one
    side of a plane is the hull of the vertices on that side plus the points where edges
    cross the plane. Only the winner is cut (manifold3d ``split_by_plane``).
    """
    import manifold3d

    mesh = piece.to_mesh64()
    pts = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3]
    tri = np.asarray(mesh.tri_verts, dtype=np.int64)
    edges = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    edges = edges[edges[:, 0] < edges[:, 1]]
    p0, p1 = pts[edges[:, 0]], pts[edges[:, 1]]
    centre = pts.mean(axis=0)
    low = pts.min(axis=0)
    extent = np.ptp(pts, axis=0)
    hull_points = manifold3d.Manifold.hull_points
    best: tuple[float, int, float] | None = None
    for axis in range(3):
        if extent[axis] <= 0:
            continue
        for fraction in CUT_FRACTIONS:
            at = float(centre[axis] if fraction == 0.5 else low[axis] + fraction * extent[axis])
            d0, d1 = p0[:, axis] - at, p1[:, axis] - at
            crossing = (d0 < 0) != (d1 < 0)
            t = d0[crossing] / (d0[crossing] - d1[crossing])
            cut = p0[crossing] + t[:, None] * (p1[crossing] - p0[crossing])
            below = pts[:, axis] < at
            a, b = np.concatenate([pts[below], cut]), np.concatenate([pts[~below], cut])
            if len(cut) < 3 or len(a) < 4 or len(b) < 4:
                continue
            cost = float(hull_points(a).volume()) + float(hull_points(b).volume())
            if best is None or cost < best[0]:
                best = (cost, axis, at)
    if best is None:
        axis = int(np.argmax(extent))
        best = (0.0, axis, float(centre[axis]))
    _, axis, at = best
    normal = [0.0, 0.0, 0.0]
    normal[axis] = 1.0
    first, second = piece.split_by_plane(tuple(normal), at)
    return first, second


def _budget(hull: Any, max_vertices: int) -> ConvexPiece:
    """The hull as a :class:`ConvexPiece` with at most ``max_vertices`` vertices."""
    import manifold3d

    mesh = hull.to_mesh64()
    verts = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3]
    if len(verts) > max_vertices:
        verts = _outer_polytope(verts, np.asarray(mesh.tri_verts, np.int64), max_vertices)
        mesh = manifold3d.Manifold.hull_points(verts).to_mesh64()
        verts = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3]
    tris = np.asarray(mesh.tri_verts, dtype=np.int64)
    return ConvexPiece(vertices=verts.copy(), triangles=tris.astype(np.int32))


def _outer_polytope(
    verts: NDArray[np.float64], tris: NDArray[np.int64], max_vertices: int
) -> NDArray[np.float64]:
    """Vertices of a polytope containing ``verts``, bounded by few support planes.

    The plane normals are area-weighted spherical k-means centres of the hull's face
    normals (farthest-point initialisation, deterministic); each plane is pushed out to
    the support value of ``verts``, so the polytope contains the hull. ``k`` planes in
    general position give at most ``2k - 4`` vertices; ``k`` shrinks until the budget holds.
    """
    from scipy.spatial import ConvexHull, HalfspaceIntersection

    p = verts[tris]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    area = np.linalg.norm(n, axis=1)
    keep = area > 0
    unit, weight = n[keep] / area[keep, None], area[keep]
    centre = verts.mean(axis=0)
    planes = max(4, (max_vertices + 4) // 2)
    while planes >= 4:
        normals = _spherical_kmeans(unit, weight, min(planes, len(unit)))
        offsets = (verts @ normals.T).max(axis=0)
        halfspaces = np.concatenate([normals, -offsets[:, None]], axis=1)
        try:
            corners = HalfspaceIntersection(halfspaces, centre).intersections
            hull = ConvexHull(corners)
        except Exception:  # unbounded or degenerate (qhull raises its own error types)
            planes -= 1
            continue
        if len(hull.vertices) <= max_vertices:
            return np.asarray(corners[hull.vertices], dtype=np.float64)
        planes -= max(1, (len(hull.vertices) - max_vertices) // 2)
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    return np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )


def _spherical_kmeans(
    unit: NDArray[np.float64], weight: NDArray[np.float64], k: int, rounds: int = 8
) -> NDArray[np.float64]:
    """``k`` unit directions clustering ``unit`` (weighted), farthest-point initialised."""
    chosen = [int(np.argmax(weight))]
    distance = 1.0 - unit @ unit[chosen[0]]
    for _ in range(k - 1):
        j = int(np.argmax(distance * weight))
        chosen.append(j)
        distance = np.minimum(distance, 1.0 - unit @ unit[j])
    centres = unit[chosen].copy()
    for _ in range(rounds):
        label = np.argmax(unit @ centres.T, axis=1)
        acc = np.zeros_like(centres)
        np.add.at(acc, label, unit * weight[:, None])
        norm = np.linalg.norm(acc, axis=1)
        centres = np.where(norm[:, None] > 0, acc / np.maximum(norm, 1e-300)[:, None], centres)
    return centres
