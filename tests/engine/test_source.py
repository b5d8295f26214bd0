"""The source a fracture cuts: its cached edge pairing and unit corner normals."""

from __future__ import annotations

import numpy as np

from cleave.engine.fracture import as_source
from cleave.engine.source import _edge_pairs
from tests.engine.conftest import prepared


def test_edge_pairs_match_every_edge_of_a_closed_mesh_once() -> None:
    src = as_source(prepared("stanford-bunny.obj"))
    pairs = src.edge_pairs()
    assert pairs is not None
    tri = src.surface.triangles.astype(np.int64)
    assert len(pairs) * 2 == 3 * len(tri)
    t, k, u, j = pairs.T
    # edge k of t runs from corner k to k + 1; it is edge j of u reversed
    assert np.array_equal(tri[t, k], tri[u, (j + 1) % 3])
    assert np.array_equal(tri[t, (k + 1) % 3], tri[u, j])
    used = np.zeros((len(tri), 3), dtype=int)
    np.add.at(used, (t, k), 1)
    np.add.at(used, (u, j), 1)
    assert np.all(used == 1)  # every half-edge in exactly one pair


def test_edge_pairs_refuse_open_and_non_manifold_meshes() -> None:
    tet = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]], dtype=np.int64)
    assert _edge_pairs(tet, 4) is not None
    assert _edge_pairs(tet[:3], 4) is None  # a hole
    flipped = tet.copy()
    flipped[0] = flipped[0][::-1]
    assert _edge_pairs(flipped, 4) is None  # two triangles use an edge the same way
    doubled = np.vstack([tet, tet[:, ::-1]])
    assert _edge_pairs(doubled, 4) is None  # four triangles on an edge


def test_unit_corner_normals_are_unit_where_the_source_has_a_normal() -> None:
    src = as_source(prepared("spot.obj"))
    unit = src.unit_corner_normals().astype(np.float64)
    length = np.linalg.norm(src.corner_normals.astype(np.float64), axis=2)
    ok = length > 0
    assert np.allclose(np.linalg.norm(unit, axis=2)[ok], 1.0, atol=1e-6)
    direction = src.corner_normals[ok] / length[ok][:, None]
    assert np.allclose(unit[ok], direction, atol=1e-6)


def test_the_allocator_keeps_freed_memory_on_linux() -> None:
    import sys

    from cleave.allocator import keep_freed_memory

    applied = keep_freed_memory()
    assert keep_freed_memory() is applied  # once per process
    if sys.platform.startswith("linux"):
        assert applied  # glibc's mallopt took both settings


def test_edge_adjacency_is_the_edge_pairing_per_triangle() -> None:
    src = as_source(prepared("spot.obj"))
    pairs, adj = src.edge_pairs(), src.edge_adjacency()
    assert pairs is not None and adj is not None
    assert adj.shape == (len(src.surface.triangles), 3) and adj.dtype == np.int32
    t, k, u, j = pairs.T
    assert np.array_equal(adj[t, k], u) and np.array_equal(adj[u, j], t)
    assert src.edge_adjacency() is adj  # cached
