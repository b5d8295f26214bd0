"""Independent checks of bounded Voronoi cells (used by geometry and pattern tests)."""

from __future__ import annotations

from collections import Counter

import numpy as np
from numpy.typing import NDArray

from cleave_geometry import ConvexPolytope, VoronoiCells


def assert_valid_cells(cells: VoronoiCells, region: ConvexPolytope, tol: float = 1e-9) -> None:
    """Every invariant the pattern issue lists, checked from the flat arrays."""
    n = cells.count
    region_volume = region.volume
    # Volumes: all positive, summing to the region's.
    assert np.all(cells.volumes > 0), "empty cell"
    assert abs(cells.volumes.sum() - region_volume) <= 1e-9 * region_volume
    interior_faces: dict[tuple[int, int], list[tuple[float, NDArray[np.float64]]]] = {}
    for i in range(n):
        v0, v1 = cells.cell_vertex_offsets[i], cells.cell_vertex_offsets[i + 1]
        verts = cells.vertices[v0:v1]
        scale = max(1.0, float(np.abs(verts).max()))
        f0, f1 = cells.cell_face_offsets[i], cells.cell_face_offsets[i + 1]
        normals = cells.face_normals[f0:f1]
        offsets = cells.face_offsets[f0:f1]
        # Convex, and contains its site strictly.
        assert np.all(verts @ normals.T <= offsets + tol * scale), f"cell {i} not convex"
        assert np.all(normals @ cells.sites[i] < offsets), f"cell {i} misses its site"
        assert np.allclose(np.linalg.norm(normals, axis=1), 1.0)
        edges: Counter[tuple[int, int]] = Counter()
        for f in range(f0, f1):
            ring = cells.face_vertices[
                cells.face_vertex_offsets[f] : cells.face_vertex_offsets[f + 1]
            ]
            assert len(ring) >= 3
            pts = verts[ring]
            # Planar, on the stored plane, wound outward (Newell normal agrees).
            assert np.allclose(pts @ cells.face_normals[f], cells.face_offsets[f], atol=tol * scale)
            newell = 0.5 * np.cross(pts, np.roll(pts, -1, axis=0)).sum(axis=0)
            area = float(np.linalg.norm(newell))
            assert abs(area - cells.face_areas[f]) <= 1e-9 * max(1.0, area)
            if area > 1e-12:
                assert newell @ cells.face_normals[f] > 0, f"cell {i} face {f} wound inward"
            for a, b in zip(ring, np.roll(ring, -1), strict=True):
                edges[(int(a), int(b))] += 1
            nb = int(cells.face_neighbors[f])
            if nb >= 0:
                interior_faces.setdefault((min(i, nb), max(i, nb)), []).append(
                    (area, cells.face_normals[f] * (1 if i < nb else -1))
                )
        # Closed: every directed edge has its reverse exactly once.
        for (a, b), count in edges.items():
            assert count == 1 and edges.get((b, a)) == 1, f"cell {i} is not closed at {a}-{b}"
    for pair, sides in interior_faces.items():
        big = max(s[0] for s in sides)
        if big <= 1e-10:
            continue  # a face of zero area may be present on one side only
        assert len(sides) == 2, f"face {pair} appears {len(sides)} time(s)"
        (a1, n1), (a2, n2) = sides
        assert abs(a1 - a2) <= 1e-9 * max(1.0, big), f"face {pair} areas differ"
        assert np.allclose(n1, n2), f"face {pair} normals are not opposite"


def assert_partition(
    cells: VoronoiCells,
    region: ConvexPolytope,
    samples: int = 4000,
    seed: int = 0,
    metric: NDArray[np.float64] | None = None,
) -> None:
    """Random points of the region: each inside exactly the cell of its nearest site
    (distance ``|metric^-1 (x - site)|`` for anisotropic patterns)."""
    rng = np.random.default_rng(seed)
    lo, hi = region.vertices.min(axis=0), region.vertices.max(axis=0)
    pts = rng.uniform(lo, hi, (samples * 2, 3))
    pts = pts[region.contains(pts, tol=-1e-9)][:samples]
    inv = np.eye(3) if metric is None else np.linalg.inv(metric)
    d2 = (((pts[:, None, :] - cells.sites[None, :, :]) @ inv.T) ** 2).sum(axis=2)
    nearest = np.argmin(d2, axis=1)
    hits = np.zeros(len(pts), dtype=int)
    owner = np.full(len(pts), -1)
    for i in range(cells.count):
        f0, f1 = cells.cell_face_offsets[i], cells.cell_face_offsets[i + 1]
        inside = np.all(
            pts @ cells.face_normals[f0:f1].T <= cells.face_offsets[f0:f1] + 1e-12, axis=1
        )
        hits += inside
        owner[inside] = i
    # Points exactly on a shared face may be in two cells; random points never are.
    assert np.all(hits == 1), "cells overlap or leave gaps"
    sorted_d = np.sort(d2, axis=1)
    clear = (
        sorted_d[:, 0] < sorted_d[:, min(1, cells.count - 1)] - 1e-9 if cells.count > 1 else None
    )
    if clear is not None:
        assert np.array_equal(owner[clear], nearest[clear]), (
            "a point is not in its nearest site's cell"
        )
