"""The source a fracture cuts: its cached edge pairing and unit corner normals."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from cleave.engine.fracture import as_source
from cleave.engine.source.inside import _count, _one_cell, _yz_grid, inside_surface
from cleave.engine.source.surface import _edge_pairs, spatially_ordered
from cleave.errors import FractureError
from cleave.prep.model import SurfaceMesh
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


def _corner_rows(s: SurfaceMesh) -> set[bytes]:
    """Every triangle as its corners' positions and attributes (order-free identity)."""
    n = s.triangle_count
    parts = [
        s.positions[s.triangles].reshape(n, -1).astype(np.float64),
        s.corner_normals.reshape(n, -1).astype(np.float64),
        s.materials.reshape(n, 1).astype(np.float64),
        s.generated.reshape(n, 1).astype(np.float64),
    ]
    if s.corner_uvs is not None:
        parts.append(s.corner_uvs.reshape(n, -1).astype(np.float64))
    rows = np.hstack(parts)
    return {r.tobytes() for r in rows}


def test_the_source_is_the_same_surface_in_spatial_order() -> None:
    pm = prepared("spot.obj")
    src = as_source(pm)
    s, orig = src.surface, pm.surface
    assert s.triangle_count == orig.triangle_count
    assert len(s.positions) == len(orig.positions)
    assert _corner_rows(s) == _corner_rows(orig)  # same triangles, same attributes

    # vertices numbered by first use
    first = np.unique(s.triangles.reshape(-1), return_index=True)[1]
    assert np.all(np.diff(s.triangles.reshape(-1)[np.sort(first)]) == 1)


def test_spatial_order_keeps_unused_vertices_and_refuses_bad_indices() -> None:
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [9, 9, 9]], dtype=np.float64)
    tri = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]], dtype=np.int32)
    n = len(tri)
    s = SurfaceMesh(
        pos,
        tri,
        None,
        np.zeros((n, 3, 3), dtype=np.float32),
        np.zeros(n, dtype=np.int32),
        np.zeros(n, dtype=bool),
    )
    out = spatially_ordered(s)
    assert out.positions[-1].tolist() == [9, 9, 9] and len(out.positions) == 5
    assert _corner_rows(out) == _corner_rows(s)
    bad = SurfaceMesh(pos, tri + 3, None, s.corner_normals, s.materials, s.generated)
    with pytest.raises(FractureError, match="vertex"):
        spatially_ordered(bad)


def test_point_queries_by_one_cell_and_by_the_grid_agree() -> None:
    """Few queries test every triangle (a one-cell grid); the answers are the grid's, on
    points inside, outside, at vertices, edge midpoints and on the box's faces."""
    sphere = trimesh.creation.icosphere(subdivisions=4)
    p = np.ascontiguousarray(sphere.vertices, dtype=np.float64)
    t = np.ascontiguousarray(sphere.faces, dtype=np.int64)
    rng = np.random.default_rng(5)
    q = np.concatenate(
        [
            rng.uniform(-1.1, 1.1, (400, 3)),
            p[:100],
            0.5 * (p[t[:100, 0]] + p[t[:100, 1]]),
            [[0.0, p[:, 1].max(), 0.0], [0.0, 0.0, p[:, 2].min()]],
        ]
    )
    direct = _count(p, t, *_one_cell(p, t), q)
    grid = _count(p, t, *_yz_grid(p, t), q)
    assert np.array_equal(direct, grid)
    assert direct[:400].any() and not direct[:400].all()
    assert np.array_equal(inside_surface(p, t, q[:3]), grid[:3])
