"""The triangle grid: box queries return every triangle whose box overlaps, and few others."""

from __future__ import annotations

import numpy as np

from cleave.prep import build_grid
from tests.prep.conftest import prepared


def test_box_queries_match_brute_force_on_the_bunny() -> None:
    p = prepared("stanford-bunny")
    grid = p.grid
    assert grid is not None
    s = p.surface
    tri = s.positions[s.triangles]
    tlo, thi = tri.min(axis=1), tri.max(axis=1)
    rng = np.random.default_rng(3)
    lo_all, hi_all = p.bounds
    size = float(np.max(hi_all - lo_all))
    for _ in range(25):
        centre = rng.uniform(lo_all, hi_all)
        half = rng.uniform(0.01, 0.2) * size
        lo, hi = centre - half, centre + half
        truth = np.flatnonzero(np.all((tlo <= hi) & (thi >= lo), axis=1))
        found = grid.query_box(lo, hi)
        assert set(truth.tolist()) <= set(found.tolist())
        # local: a small box touches a small fraction of the mesh
        if half < 0.03 * size:
            assert len(found) < 0.1 * len(s.triangles)


def test_every_triangle_is_in_the_grid_and_rebuild_is_identical() -> None:
    s = prepared("teapot").surface
    grid = build_grid(s.positions, s.triangles)
    assert set(np.unique(grid.items).tolist()) == set(range(len(s.triangles)))
    assert grid.starts[-1] == len(grid.items) and np.all(np.diff(grid.starts) >= 0)
    again = build_grid(s.positions, s.triangles)
    np.testing.assert_array_equal(grid.items, again.items)
    assert grid.query_box(np.full(3, 1e9), np.full(3, 2e9)).size == 0
