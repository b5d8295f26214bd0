"""Topology helpers against brute force and small known cases."""

from __future__ import annotations

import numpy as np
import pytest

from cleave.prep import topology as topo


@pytest.mark.parametrize("n", [0, 1, 2, 40, 400])
def test_box_overlap_pairs_match_brute_force(n: int) -> None:
    rng = np.random.default_rng(n)
    lo = rng.random((n, 3))
    hi = lo + rng.random((n, 3)) * 0.3
    pairs = topo.box_overlap_pairs(lo, hi)
    overlap = np.all((lo[:, None] < hi[None]) & (lo[None] < hi[:, None]), axis=2)
    expected = np.argwhere(np.triu(overlap, k=1))
    assert pairs is not None
    np.testing.assert_array_equal(pairs.reshape(-1, 2), expected.reshape(-1, 2))
    if n >= 40:
        assert topo.box_overlap_pairs(lo, hi, limit=1) is None


def test_open_box_has_one_boundary_loop_and_a_consistent_winding() -> None:
    # a unit cube without its top face (two triangles): one loop of four edges
    tris = np.array(
        [[0, 2, 1], [0, 3, 2], [0, 1, 5], [0, 5, 4], [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6],
         [3, 0, 4], [3, 4, 7]]
    )  # fmt: skip
    table = topo.edge_table(tris)
    assert int(table.boundary.sum()) == 4 and not table.non_manifold.any()
    loops = topo.boundary_loops(tris, table)
    assert len(loops) == 1 and sorted(loops[0].tolist()) == [4, 5, 6, 7]
    flips, conflicts = topo.orientation_flips(tris, table)
    assert conflicts == 0 and not flips.any()
    mixed = tris.copy()
    mixed[[1, 4, 7]] = mixed[[1, 4, 7], ::-1]
    flips, conflicts = topo.orientation_flips(mixed, topo.edge_table(mixed))
    assert conflicts == 0 and sorted(np.flatnonzero(flips ^ flips[0]).tolist()) == [1, 4, 7]


def test_a_triangle_soup_has_one_sheet_per_triangle_quickly() -> None:
    soup = np.arange(3 * 50_000).reshape(-1, 3)
    count, labels = topo.sheets(soup)
    assert count == 50_000 and len(np.unique(labels)) == 50_000
    flips, conflicts = topo.orientation_flips(soup)
    assert not flips.any() and conflicts == 0
