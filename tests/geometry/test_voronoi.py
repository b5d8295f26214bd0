"""Bounded Voronoi cells: exact, closed, convex, partitioning, deterministic."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import HalfspaceIntersection

from cleave_geometry import GeometryError, cube, geodesic_sphere, voronoi_cells
from tests.geometry.cell_checks import assert_partition, assert_valid_cells

CUBE = cube()
SPHERE = geodesic_sphere()


@pytest.mark.parametrize("n", [1, 2, 3, 10, 200, 2000])
def test_uniform_cells_are_valid_and_partition_the_cube(n: int) -> None:
    sites = np.random.default_rng(n).uniform(-0.99, 0.99, (n, 3))
    cells = voronoi_cells(sites, CUBE)
    assert_valid_cells(cells, CUBE)
    if n <= 200:
        assert_partition(cells, CUBE)


def test_cells_in_the_sphere_sum_to_its_polyhedron() -> None:
    rng = np.random.default_rng(4)
    sites = rng.uniform(-0.55, 0.55, (300, 3))
    cells = voronoi_cells(sites, SPHERE)
    assert_valid_cells(cells, SPHERE)
    assert_partition(cells, SPHERE, samples=1500)
    assert len(SPHERE.faces) == 320


def test_cell_vertices_match_scipy_halfspace_intersection() -> None:
    rng = np.random.default_rng(7)
    sites = rng.uniform(-0.9, 0.9, (60, 3))
    cells = voronoi_cells(sites, CUBE)
    box = np.hstack([CUBE.normals, -CUBE.offsets[:, None]])
    for i in range(0, 60, 7):
        others = np.delete(np.arange(60), i)
        normals = sites[others] - sites[i]
        offsets = np.einsum("ij,ij->i", normals, 0.5 * (sites[others] + sites[i]))
        hs = np.vstack([np.column_stack([normals, -offsets]), box])
        ref = HalfspaceIntersection(hs, sites[i]).intersections
        ref = np.unique(np.round(ref, 9), axis=0)
        ours = cells.vertices[cells.cell_vertex_offsets[i] : cells.cell_vertex_offsets[i + 1]]
        assert np.array_equal(np.unique(np.round(ours, 9), axis=0), ref)


def test_perfect_grid_gives_equal_cubes() -> None:
    g = (np.arange(4) + 0.5) / 2 - 1
    sites = np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T.copy()
    cells = voronoi_cells(sites, CUBE)
    assert_valid_cells(cells, CUBE)
    assert np.allclose(cells.volumes, 0.125, rtol=1e-12)
    assert np.all(np.diff(cells.cell_face_offsets) == 6)


def test_coplanar_sites_give_prisms() -> None:
    rng = np.random.default_rng(3)
    sites = np.column_stack([rng.uniform(-0.9, 0.9, (50, 2)), np.zeros(50)])
    cells = voronoi_cells(sites, CUBE)
    assert_valid_cells(cells, CUBE)
    assert_partition(cells, CUBE)
    # Every cell spans the full depth z in [-1, 1].
    for i in range(50):
        z = cells.vertices[cells.cell_vertex_offsets[i] : cells.cell_vertex_offsets[i + 1], 2]
        assert z.min() == -1.0 and z.max() == 1.0


def test_results_do_not_depend_on_threads() -> None:
    sites = np.random.default_rng(11).uniform(-0.99, 0.99, (3000, 3))
    one = voronoi_cells(sites, CUBE, threads=1)
    two = voronoi_cells(sites, CUBE, threads=2)
    again = voronoi_cells(sites, CUBE, threads=2, neighbours=8)
    for name in ("vertices", "face_vertices", "face_neighbors", "volumes", "face_areas"):
        assert np.array_equal(getattr(one, name), getattr(two, name)), name
    # Fewer pre-fetched neighbours only changes how many cells need the second pass.
    assert np.array_equal(one.face_neighbors, again.face_neighbors)
    assert np.allclose(one.volumes, again.volumes, rtol=0, atol=1e-15)


@pytest.mark.parametrize("gap", [0.0, 1e-9, 1e-6])
def test_coincident_sites_are_refused(gap: float) -> None:
    sites = np.array([[0.1, 0.2, 0.3], [0.5, 0.5, 0.5], [0.1, 0.2, 0.3 + gap]])
    with pytest.raises(GeometryError, match="sites 0 and 2 coincide"):
        voronoi_cells(sites, CUBE)


def test_the_first_coincident_pair_is_named_whichever_chunk_finds_it() -> None:
    """Each thread's chunk queries its own neighbours: the pair reported is still the
    one with the smallest index, as with one chunk."""
    sites = np.random.default_rng(9).uniform(-0.9, 0.9, (3000, 3))
    sites[2900] = sites[2000] + 1e-9
    sites[2500] = sites[40]
    for threads in (1, 2, 4):
        with pytest.raises(GeometryError, match="sites 40 and 2500 coincide"):
            voronoi_cells(sites, CUBE, threads=threads)


def test_sites_just_above_the_separation_limit_are_exact() -> None:
    rng = np.random.default_rng(5)
    base = rng.uniform(-0.8, 0.8, (30, 3))
    sites = np.vstack([base, base[:10] + 3e-6])
    cells = voronoi_cells(sites, CUBE)
    assert_valid_cells(cells, CUBE)


@pytest.mark.parametrize(
    ("sites", "message"),
    [
        (np.array([[0.0, 0.0, 1.5]]), "not strictly inside"),
        (np.array([[0.0, 0.0, 1.0]]), "not strictly inside"),
        (np.array([[np.nan, 0.0, 0.0]]), "finite"),
        (np.zeros((0, 3)), "non-empty"),
        (np.zeros((3, 2)), "shape"),
    ],
)
def test_bad_sites_are_refused(sites: np.ndarray, message: str) -> None:
    with pytest.raises(GeometryError, match=message):
        voronoi_cells(sites, CUBE)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(*[st.floats(-0.999, 0.999, allow_nan=False)] * 3), min_size=1, max_size=60
    ).filter(
        lambda pts: (
            len(pts) < 2
            or np.min(
                np.linalg.norm(np.array(pts)[:, None] - np.array(pts)[None], axis=2)
                + np.eye(len(pts)) * 9
            )
            > 2e-6
        )
    )
)
def test_arbitrary_site_sets_satisfy_the_invariants(pts: list[tuple[float, float, float]]) -> None:
    cells = voronoi_cells(np.array(pts), CUBE)
    assert_valid_cells(cells, CUBE)


@settings(max_examples=20, deadline=None)
@given(st.integers(1, 400), st.integers(0, 2**32 - 1))
def test_grid_snapped_sites_satisfy_the_invariants(n: int, seed: int) -> None:
    # Sites on a coarse lattice: many cospherical and coplanar configurations.
    rng = np.random.default_rng(seed)
    lattice = rng.integers(-4, 5, (n, 3)) / 4.5
    sites = np.unique(lattice, axis=0)
    cells = voronoi_cells(sites, CUBE)
    assert_valid_cells(cells, CUBE)
