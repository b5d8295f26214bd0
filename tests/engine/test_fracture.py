"""Fracture invariants on real meshes and several pattern kinds."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import cleave_patterns
from cleave.engine import FractureOptions, FractureRequest, as_source, fracture, fracture_stream
from tests.engine.conftest import centre, covering_scale, prepared
from tests.engine.invariants import (
    check_closed,
    check_in_cells,
    check_interior_faces,
    check_volume_and_area,
)

CLOSED = [
    ("cow.obj", "uniform-64"),
    ("fandisk.obj", "glass"),
    ("spot.obj", "splinters"),
    ("homer.obj", "bricks"),
    pytest.param("rocker-arm.obj", "impact-200", marks=pytest.mark.slow),  # 10-20 s
    pytest.param("cheburashka.obj", "uniform-200", marks=pytest.mark.slow),
]


@pytest.mark.parametrize(("name", "pattern"), CLOSED)
def test_closed_meshes_keep_every_invariant(name: str, pattern: str) -> None:
    pm = prepared(name)
    pat = cleave_patterns.build(pattern)
    stream = fracture_stream(
        pm, pat, FractureRequest(centre(pm), (0.3, -0.2, 1.0), None, covering_scale(pm) / 2, 3)
    )
    result = stream.result()
    assert result.fallback is None, result.fallback
    assert len(result.fragments) > 5
    check_closed(result)
    check_volume_and_area(result, pm)
    check_in_cells(stream, result)
    check_interior_faces(stream, result)


def test_fast_kernel_matches_manifold_reference() -> None:
    pm = prepared("cow.obj")
    pat = cleave_patterns.build("uniform-64")
    req = FractureRequest(centre(pm), (0.0, 0.0, 1.0), None, covering_scale(pm) / 2, 1)
    fast = fracture(pm, pat, req)
    ref = fracture(pm, pat, replace(req, options=FractureOptions(kernel="manifold")))
    assert not fast.fallback
    vol = as_source(pm).volume

    def per_cell(r: object) -> dict[int, float]:
        out: dict[int, float] = {}
        for f in r.fragments:  # type: ignore[attr-defined]
            out[f.cell] = out.get(f.cell, 0.0) + f.volume
        return out

    a, b = per_cell(fast), per_cell(ref)
    check_closed(ref)
    check_volume_and_area(ref, pm)
    assert a.keys() == b.keys()
    for c in a:
        assert abs(a[c] - b[c]) <= 1e-9 * vol


def test_exterior_uvs_match_the_input() -> None:
    pm = prepared("spot.obj")
    src = as_source(pm)
    r = fracture(
        pm,
        cleave_patterns.build("uniform-64"),
        FractureRequest(centre(pm), (0, 0, 1), None, covering_scale(pm) / 2, 0),
    )
    stri = src.surface.positions[src.surface.triangles]
    checked = 0
    for f in r.fragments[:12]:
        ext = np.flatnonzero(~np.asarray(f.mesh.generated))[:40]
        cent = f.mesh.positions[f.mesh.triangles[ext]].mean(axis=1)
        uv = np.asarray(f.mesh.corner_uvs)[ext].mean(axis=1)
        for q, got in zip(cent, uv, strict=True):
            # the source triangle containing the point, found geometrically
            tid, bary = _locate(stri, q)
            want = bary @ src.corner_uvs[tid].astype(np.float64)
            assert np.allclose(got, want, atol=1e-4)
            checked += 1
    assert checked > 100


def _locate(tri: np.ndarray, q: np.ndarray) -> tuple[int, np.ndarray]:
    """The triangle of ``tri`` (n, 3, 3) that contains point ``q``, and its barycentrics."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    n = np.cross(b - a, c - a)
    area2 = np.einsum("ij,ij->i", n, n)
    dist = np.abs(np.einsum("ij,ij->i", q - a, n)) / np.sqrt(area2)
    wa = np.einsum("ij,ij->i", np.cross(c - b, q - b), n) / area2
    wb = np.einsum("ij,ij->i", np.cross(a - c, q - c), n) / area2
    wc = 1.0 - wa - wb
    score = dist + np.maximum(0, -np.minimum(np.minimum(wa, wb), wc))
    i = int(np.argmin(score))
    return i, np.array([wa[i], wb[i], wc[i]])


def test_local_fracture_breaks_only_cells_within_the_radius() -> None:
    pm = prepared("cow.obj")
    pat = cleave_patterns.build("uniform-200")
    pos = pm.surface.positions
    impact = pos[int(np.argmax(pos[:, 0]))]
    scale = covering_scale(pm) / 2
    radius = 0.25 * scale
    stream = fracture_stream(pm, pat, FractureRequest(impact, None, radius, scale, 0))
    r = stream.result()
    assert r.fallback is None, r.fallback
    d = np.linalg.norm(stream.cells.sites - impact, axis=1)
    broken = {f.cell for f in r.fragments if not f.remainder}
    assert broken and all(d[c] <= radius for c in broken)
    rem = [f for f in r.fragments if f.remainder]
    assert rem and all(f.cell == -1 for f in rem)
    assert max(f.volume for f in rem) > 0.5 * pm.volume
    check_closed(r)
    check_volume_and_area(r, pm)
    check_in_cells(stream, r)


def test_mesh_outside_the_pattern_stays_with_the_remainder() -> None:
    pm = prepared("fandisk.obj")
    pat = cleave_patterns.build("uniform-64")
    stream = fracture_stream(
        pm, pat, FractureRequest(centre(pm), (1, 0, 0), None, covering_scale(pm) / 6, 0)
    )
    r = stream.result()
    rem = [f for f in r.fragments if f.remainder]
    assert rem and len(rem) < len(r.fragments)
    check_closed(r)
    check_volume_and_area(r, pm)
    check_in_cells(stream, r)


def test_tiny_pieces_are_merged_without_losing_mass() -> None:
    pm = prepared("cow.obj")
    pat = cleave_patterns.build("uniform-200")
    req = FractureRequest(centre(pm), (0, 0, 1), None, covering_scale(pm) / 2, 1)
    plain = fracture(pm, pat, req)
    assert not plain.fallback
    threshold = 0.004
    merged = fracture(pm, pat, replace(req, options=FractureOptions(min_volume=threshold)))
    small = [f for f in plain.fragments if f.volume < threshold * pm.volume]
    assert small, "the test needs tiny pieces to merge"
    assert len(merged.fragments) < len(plain.fragments)
    assert all(f.volume >= threshold * pm.volume for f in merged.fragments)
    check_closed(merged)
    check_volume_and_area(merged, pm)


def test_a_cell_that_falls_apart_gives_one_fragment_per_island() -> None:
    pm = prepared("rocker-arm.obj")
    r = fracture(
        pm,
        cleave_patterns.build("uniform-64"),
        FractureRequest(centre(pm), (0, 0, 1), None, covering_scale(pm) / 2, 2),
    )
    by_cell: dict[int, list[int]] = {}
    for f in r.fragments:
        by_cell.setdefault(f.cell, []).append(f.island)
    split = [c for c, isl in by_cell.items() if len(isl) > 1 and c >= 0]
    assert split, "expected a cell whose piece falls apart"
    for c in split:
        assert sorted(by_cell[c]) == list(range(len(by_cell[c])))
    check_closed(r)  # each island is one connected piece


@pytest.mark.parametrize(
    "name",
    ["stanford-bunny.obj", pytest.param("teapot.obj", marks=pytest.mark.slow), "suzanne.obj"],
)
def test_open_meshes_fracture_after_repair(name: str) -> None:
    pm = prepared(name)
    stream = fracture_stream(
        pm,
        cleave_patterns.build("uniform-64"),
        FractureRequest(centre(pm), (0, 0, 1), None, covering_scale(pm) / 2, 0),
    )
    r = stream.result()
    check_closed(r)
    check_volume_and_area(r, pm)
    check_in_cells(stream, r)
    # repair-added triangles are interior: they carry the interior material
    gen_area = sum(f.interior_area for f in r.fragments)
    assert gen_area > 0


def test_repeated_fracture_of_a_fragment() -> None:
    pm = prepared("cow.obj")
    first = fracture(
        pm,
        cleave_patterns.build("uniform-64"),
        FractureRequest(centre(pm), (0, 0, 1), None, covering_scale(pm) / 2, 0),
    )
    big = max(first.fragments, key=lambda f: f.volume)
    c = big.center_of_mass
    second = fracture(
        big, cleave_patterns.build("uniform-64"), FractureRequest(c, (1, 0, 0), None, None, 5)
    )
    assert all(f.parent_id == big.id for f in second.fragments)
    assert len(second.fragments) > 1
    total = sum(f.volume for f in second.fragments)
    assert abs(total - big.volume) <= 1e-6 * big.volume
    ext = sum(f.exterior_area for f in second.fragments)
    assert abs(ext - big.exterior_area) <= 1e-6 * big.exterior_area
    check_closed(second)
    assert len({f.id for f in second.fragments} | {f.id for f in first.fragments}) == len(
        second.fragments
    ) + len(first.fragments)


def test_results_are_deterministic() -> None:
    pm = prepared("spot.obj")
    pat = cleave_patterns.build("impact-200")
    a = fracture(pm, pat, FractureRequest(centre(pm), None, None, None, 9))
    b = fracture(pm, pat, FractureRequest(centre(pm), None, None, None, 9))
    assert a.id == b.id
    assert [f.id for f in a.fragments] == [f.id for f in b.fragments]
    assert a.to_glb() == b.to_glb()
    assert all(fa.to_glb() == fb.to_glb() for fa, fb in zip(a.fragments, b.fragments, strict=True))
    c = fracture(pm, pat, FractureRequest(centre(pm), None, None, None, 10))
    assert c.id != a.id


def test_sphere_region_stays_on_the_fast_path() -> None:
    # the sphere region's polytope has vertices of degree 5 and 6
    pm = prepared("homer.obj")
    spec = cleave_patterns.PatternSpec.create("uniform", 150, 3, "sphere")
    pat = cleave_patterns.generate(spec)
    stream = fracture_stream(
        pm, pat, FractureRequest(centre(pm), (0.2, 0.5, -1), None, covering_scale(pm) / 2, 0)
    )
    r = stream.result()
    assert r.fallback is None, r.fallback
    assert any(f.remainder for f in r.fragments)  # the ball does not cover the box corners
    check_closed(r)
    check_volume_and_area(r, pm)
    check_in_cells(stream, r)


def test_a_mesh_inside_one_cell_is_one_fragment() -> None:
    pm = prepared("cow.obj")
    pat = cleave_patterns.build("uniform-64")
    # a huge pattern: the whole cow lies inside the cell around the impact
    stream = fracture_stream(
        pm, pat, FractureRequest(centre(pm), (0, 0, 1), None, 1e4 * covering_scale(pm), 0)
    )
    r = stream.result()
    assert r.fallback is None, r.fallback
    assert len(r.fragments) == 1 and not r.fragments[0].remainder
    check_volume_and_area(r, pm)
    assert r.fragments[0].interior_area == 0.0


def _whole_mesh_is_the_remainder(r: object, pm: object) -> None:
    from cleave.engine import FractureResult
    from cleave.prep.model import PreparedMesh

    assert isinstance(r, FractureResult) and isinstance(pm, PreparedMesh)
    assert not r.fallback
    assert r.fragments and all(f.remainder and f.cell == -1 for f in r.fragments)
    assert all(f.interior_area == 0.0 for f in r.fragments)
    total = sum(f.volume for f in r.fragments)
    assert abs(total - pm.volume) <= 1e-9 * abs(pm.volume)
    check_closed(r)
    check_volume_and_area(r, pm)


@pytest.mark.parametrize("cells", [1, 8])
def test_a_pattern_that_misses_the_mesh_leaves_it_whole(cells: int) -> None:
    """Regression: cells that miss the mesh entirely (no clipped triangle edge on any cap
    plane) once crashed the fast path building the cap groups."""
    from cleave.api.sample import sample_obj
    from cleave.prep import prepare_mesh
    from cleave_patterns import PatternSpec, generate

    pm = prepare_mesh(sample_obj(), "sample.obj")
    pat = generate(PatternSpec.create("uniform", cells, 0))
    # the sample rock spans about ±1; the pattern is small and far away
    _whole_mesh_is_the_remainder(fracture(pm, pat, FractureRequest([0, 0, 5], scale=0.1)), pm)
    _whole_mesh_is_the_remainder(fracture(pm, pat, FractureRequest([0, 0, 5], scale=1.0)), pm)
    # by default the pattern is scaled to reach the whole mesh from the impact: no remainder
    covered = fracture(pm, pat, FractureRequest([0, 0, 5]))
    assert covered.fragments and not any(f.remainder for f in covered.fragments)


def test_small_pattern_beside_a_real_mesh_leaves_it_whole() -> None:
    pm = prepared("fandisk.obj")
    lo, hi = pm.bounds
    far = [float(x) for x in hi + 3.0 * (hi - lo)]
    pat = cleave_patterns.build("uniform-64")
    _whole_mesh_is_the_remainder(
        fracture(
            pm, pat, FractureRequest(far, (1, 0, 0), None, 0.05 * float(np.linalg.norm(hi - lo)), 0)
        ),
        pm,
    )
