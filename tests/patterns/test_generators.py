"""Every generator makes valid patterns, deterministically, with its documented shape."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from cleave_patterns import PatternError, PatternSpec, Region, generate, to_bytes
from cleave_patterns.sites import stretch_matrix
from tests.geometry.cell_checks import assert_partition, assert_valid_cells

KIND_CASES: list[tuple[str, dict[str, Any]]] = [
    ("uniform", {}),
    ("clustered", {}),
    ("clustered", {"clusters": 4, "cluster_radius": 0.2}),
    ("radial", {}),
    ("radial", {"layers": 3, "jitter": 0.5}),
    ("lloyd", {"iterations": 3}),
    ("anisotropic", {}),
    ("anisotropic", {"scale": [3, 1, 0.5], "rotation": [10, 20, 30]}),
    ("grid", {}),
    ("grid", {"stagger": True, "jitter": 0.0}),
]


def _valid_cases() -> list[Any]:
    """Every kind case at every count in both regions, except the combinations the spec
    refuses (grid bricks tile the cube only; no more clusters than cells): those are
    tested as refusals in test_bad_parameters_are_refused and
    test_bad_points_seeds_and_regions_are_refused."""
    cases = []
    for region in ("cube", "sphere"):
        for cells in (1, 2, 5, 64):
            for i, (kind, params) in enumerate(KIND_CASES):
                if kind == "grid" and region == "sphere":
                    continue
                if params.get("clusters", 0) > cells:
                    continue
                case_id = f"{region}-{cells}-{kind}-{i}"
                cases.append(pytest.param(kind, params, cells, region, id=case_id))
    return cases


@pytest.mark.parametrize(("kind", "params", "cells", "region"), _valid_cases())
def test_every_kind_makes_valid_cells(
    kind: str, params: dict[str, Any], cells: int, region: str
) -> None:
    spec = PatternSpec.create(kind, cells, seed=5, region=region, **params)
    pattern = generate(spec)
    assert pattern.count == cells
    assert_valid_cells(pattern.cells, spec.region.polytope)
    metric = stretch_matrix(spec.params) if kind == "anisotropic" else None
    assert_partition(pattern.cells, spec.region.polytope, samples=800, metric=metric)


@pytest.mark.slow  # 1-20 s a case, 70 s in all
@pytest.mark.parametrize(
    ("kind", "params"),
    [
        ("uniform", {}),
        ("clustered", {"bias": 2.0}),
        ("clustered", {"bias": 10.0}),
        ("clustered", {"clusters": 40}),
        ("radial", {}),
        ("radial", {"layers": 2}),
        ("lloyd", {"iterations": 3}),
        ("anisotropic", {"rotation": [10, 20, 30]}),
        ("grid", {"stagger": True}),
        ("points", {"points": np.random.default_rng(8).uniform(-0.99, 0.99, (5000, 3)).tolist()}),
    ],
)
def test_every_kind_scales_to_5000_cells(kind: str, params: dict[str, Any]) -> None:
    spec = PatternSpec.create(kind, 5000, seed=2, **params)
    pattern = generate(spec)
    assert pattern.count == 5000
    assert_valid_cells(pattern.cells, spec.region.polytope)


@pytest.mark.parametrize(("kind", "params"), KIND_CASES)
def test_same_spec_gives_identical_bytes_and_other_seeds_differ(
    kind: str, params: dict[str, Any]
) -> None:
    a = to_bytes(generate(PatternSpec.create(kind, 40, seed=9, **params)))
    b = to_bytes(generate(PatternSpec.create(kind, 40, seed=9, **params)))
    c = to_bytes(generate(PatternSpec.create(kind, 40, seed=10, **params)))
    assert a == b
    if not (kind == "grid" and params.get("jitter") == 0.0):
        assert a != c


def test_points_kind_uses_the_given_sites() -> None:
    pts = [[0.1, 0.2, 0.3], [-0.5, 0.5, 0.0], [0.9, -0.9, 0.9]]
    pattern = generate(PatternSpec.create("points", points=pts))
    assert pattern.count == 3
    assert np.array_equal(pattern.cells.sites, np.array(pts))


def _distance_volume_correlation(kind: str, **params: Any) -> float:
    p = generate(PatternSpec.create(kind, 400, seed=3, **params))
    dist = np.linalg.norm(p.cells.sites, axis=1)
    return float(np.corrcoef(dist, np.log(p.cells.volumes))[0, 1])


def test_clustered_cells_grow_with_distance_from_the_impact() -> None:
    assert _distance_volume_correlation("clustered", bias=1.5) > 0.6
    assert abs(_distance_volume_correlation("uniform")) < 0.3
    p = generate(PatternSpec.create("clustered", 400, seed=3, bias=2.0))
    near = p.cells.volumes[np.linalg.norm(p.cells.sites, axis=1) < 0.2]
    assert near.mean() < 0.1 * p.cells.volumes.mean()


def test_radial_glass_has_sectors_and_rings_through_the_thickness() -> None:
    p = generate(PatternSpec.create("radial", 60, seed=1, jitter=0.0))
    assert np.all(p.cells.sites[:, 2] == 0.0)
    radii = np.round(np.hypot(p.cells.sites[:, 0], p.cells.sites[:, 1]), 9)
    rings = np.unique(radii)
    assert len(rings) == 6  # 60 cells / 10 sectors
    assert rings[0] == pytest.approx(0.03)  # middle of the first ring, 0.06 wide
    ratios = np.diff(rings)[1:] / np.diff(rings)[:-1]
    assert np.allclose(ratios, 1.4)  # ring widths grow geometrically
    angles = np.sort(np.arctan2(p.cells.sites[:10, 1], p.cells.sites[:10, 0]) % (2 * np.pi))
    assert np.allclose(np.diff(angles), 2 * np.pi / 10)  # 10 equal sectors
    # 80 cells would need 8 rings that leave the cube: the growth slows to fit.
    big = generate(PatternSpec.create("radial", 80, seed=1, jitter=0.0))
    assert np.max(np.hypot(big.cells.sites[:, 0], big.cells.sites[:, 1])) < 1.0
    for i in range(p.count):  # every crack goes through the pane (prism cells)
        z = p.cells.vertices[p.cells.cell_vertex_offsets[i] : p.cells.cell_vertex_offsets[i + 1], 2]
        assert z.min() == -1.0 and z.max() == 1.0


def test_lloyd_relaxation_evens_out_cell_volumes() -> None:
    def spread(iterations: int) -> float:
        p = generate(PatternSpec.create("lloyd", 200, seed=4, iterations=iterations))
        return float(np.std(p.cells.volumes) / np.mean(p.cells.volumes))

    assert spread(0) > 1.5 * spread(20)


def test_anisotropic_cells_are_stretched_along_the_scaled_axis() -> None:
    p = generate(PatternSpec.create("anisotropic", 300, seed=1, scale=[1, 1, 5]))
    c = p.cells
    ext = np.array(
        [
            np.ptp(c.vertices[c.cell_vertex_offsets[i] : c.cell_vertex_offsets[i + 1]], axis=0)
            for i in range(p.count)
        ]
    )
    assert np.median(ext[:, 2] / ext[:, 0]) > 2.5


def test_unjittered_grid_gives_equal_bricks() -> None:
    p = generate(PatternSpec.create("grid", 64, jitter=0.0))
    assert p.spec.params["dims"] == [4, 4, 4]
    assert np.allclose(p.cells.volumes, 0.125, rtol=1e-12)
    prime = generate(PatternSpec.create("grid", 7))
    assert prime.spec.params["dims"] == [1, 1, 7]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("uniform", 0), "cells must be between 1 and 100000"),
        (("uniform", 100_001), "cells must be between 1 and 100000"),
        (("voronoi", 10), "unknown pattern kind 'voronoi'"),
        (("uniform", None), "cells is required"),
    ],
)
def test_bad_counts_and_kinds_are_refused(args: tuple[Any, ...], message: str) -> None:
    with pytest.raises(PatternError, match=message):
        PatternSpec.create(*args)


@pytest.mark.parametrize(
    ("kind", "params", "message"),
    [
        ("radial", {"jitter": float("nan")}, "'jitter' must be finite"),
        ("radial", {"sectors": 2}, "'sectors' must be >= 3"),
        ("radial", {"ring_scale": "x"}, "'ring_scale' must be a number"),
        ("clustered", {"bias": float("inf")}, "'bias' must be finite"),
        ("clustered", {"clusters": 11}, "clusters \\(11\\) cannot exceed cells \\(10\\)"),
        ("lloyd", {"iterations": -1}, "'iterations' must be >= 0"),
        ("lloyd", {"iterations": 2.5}, "'iterations' must be an integer"),
        ("anisotropic", {"scale": [1, 1]}, "'scale' needs three numbers"),
        ("anisotropic", {"scale": [1, 0, 1]}, "'scale' must be >= 0.05"),
        ("grid", {"dims": [2, 2, 2]}, "has 8 sites, but cells is 10"),
        ("grid", {"stagger": "yes"}, "'stagger' must be true or false"),
        ("uniform", {"jitter": 0.1}, "'jitter' does not apply to kind 'uniform'"),
    ],
)
def test_bad_parameters_are_refused(kind: str, params: dict[str, Any], message: str) -> None:
    with pytest.raises(PatternError, match=message):
        PatternSpec.create(kind, 10, **params)


def test_bad_points_seeds_and_regions_are_refused() -> None:
    with pytest.raises(PatternError, match="not strictly inside"):
        generate(PatternSpec.create("points", points=[[0, 0, 0], [0, 0, 1.0]]))
    with pytest.raises(PatternError, match="coincide"):
        generate(PatternSpec.create("points", points=[[0, 0, 0], [0, 0, 0]]))
    with pytest.raises(PatternError, match="differs from the number of points"):
        PatternSpec.create("points", 3, points=[[0, 0, 0]])
    with pytest.raises(PatternError, match="seed must be between"):
        PatternSpec.create("uniform", 3, seed=-1)
    with pytest.raises(PatternError, match="unknown region 'torus'"):
        PatternSpec.create("uniform", 3, region="torus")
    with pytest.raises(PatternError, match="needs the cube region"):
        generate(PatternSpec.create("grid", 8, region=Region("sphere")))
