"""Compound collision shapes: each fragment's shapes are convex, within the vertex budget
and the shape count, cover it (≥ 99.9 %), stay in its cell, and different fragments'
shapes do not overlap — on procedural shapes the tests build (concave, hollow) and on the
real meshes when they are there, for full, local and repeated fractures."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
import trimesh

import cleave_patterns
from cleave.engine import FractureOptions, FractureRequest, fracture
from cleave.engine.collision.report import collision_report
from cleave.engine.model import FractureResult
from cleave.prep import prepare_mesh
from cleave.prep.model import ConvexPiece, PreparedMesh
from cleave_patterns import Pattern, PatternSpec
from tests.engine.conftest import prepared


def _obj(mesh: trimesh.Trimesh, name: str) -> PreparedMesh:
    text = mesh.export(file_type="obj")
    assert isinstance(text, str)
    return prepare_mesh(text.encode(), f"{name}.obj")


@cache
def _mesh(name: str) -> PreparedMesh:
    if name == "torus":
        return _obj(trimesh.creation.torus(0.4, 0.15, major_sections=48, minor_sections=24), name)
    if name == "l-shape":
        a = trimesh.creation.box(
            (1.0, 0.3, 0.3), trimesh.transformations.translation_matrix([0.35, 0, 0])
        )
        b = trimesh.creation.box(
            (0.3, 1.0, 0.3), trimesh.transformations.translation_matrix([0, 0.35, 0])
        )
        return _obj(trimesh.boolean.union([a, b], engine="manifold"), name)
    if name == "hollow-box":  # a box with an off-centre cavity (inward shell)
        outer = trimesh.creation.box((1.0, 0.8, 0.6))
        inner = trimesh.creation.box(
            (0.4, 0.3, 0.2), trimesh.transformations.translation_matrix([0.15, 0.1, 0.05])
        )
        inner.invert()
        return _obj(trimesh.util.concatenate([outer, inner]), name)
    return prepared(f"{name}.obj")


@cache
def _pattern(cells: int, seed: int = 3) -> Pattern:
    return cleave_patterns.generate(PatternSpec.create("uniform", cells, seed, "cube"))


def _check_shapes(r: FractureResult, budget: int, max_hulls: int) -> None:
    for f in r.fragments:
        assert 1 <= len(f.hulls) <= max_hulls
        for h in f.hulls:
            _check_convex(h)
            assert len(h.vertices) <= budget


def _check_convex(h: ConvexPiece) -> None:
    v, t = h.vertices, np.asarray(h.triangles, dtype=np.int64)
    edges = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    directed = {tuple(e) for e in edges.tolist()}
    assert len(directed) == len(edges) and all((b, a) in directed for a, b in directed)
    c = v[t]
    n = np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
    side = v @ n.T - np.einsum("ij,ij->i", n, c[:, 0])
    size = float(np.max(v.max(axis=0) - v.min(axis=0)))
    assert side.max() <= 1e-9 * size * float(np.max(np.linalg.norm(n, axis=1)))  # convex, outward


def _check_fit(r: FractureResult, pm: PreparedMesh) -> dict[str, object]:
    report = collision_report(r.fragments, pm.volume)
    assert report["coverage_min"] is not None and report["coverage_min"] >= 0.999, report
    assert report["overlap"] <= 0.01, report  # of the mesh volume
    return report


CASES = [("torus", 24), ("l-shape", 16), ("hollow-box", 20)]


@pytest.mark.parametrize(("name", "cells"), CASES)
def test_full_fracture_shapes_cover_fit_and_keep_apart(name: str, cells: int) -> None:
    pm = _mesh(name)
    impact = pm.bounds.mean(axis=0) + np.array([0.05, 0.02, 0.0])
    r = fracture(pm, _pattern(cells), FractureRequest(list(impact)))
    _check_shapes(r, 64, 128)
    report = _check_fit(r, pm)
    assert report["excess_median"] is not None and report["excess_median"] <= 0.10, report


@pytest.mark.parametrize(("name", "cells"), CASES)
def test_local_fracture_remainder_shapes(name: str, cells: int) -> None:
    pm = _mesh(name)
    lo, hi = pm.bounds
    impact = lo + np.array([0.25, 0.5, 0.5]) * (hi - lo)  # in the solid of each shape
    # the pattern covers the mesh from the impact: a radius of half its size breaks some
    r = fracture(
        pm, _pattern(4 * cells), FractureRequest(list(impact), radius=0.5 * float(np.max(hi - lo)))
    )
    assert any(f.remainder for f in r.fragments) and any(not f.remainder for f in r.fragments)
    _check_shapes(r, 64, 128)
    _check_fit(r, pm)


def test_shape_budget_and_count_options_hold() -> None:
    pm = _mesh("torus")
    opts = FractureOptions(hull_vertices=32, max_hulls=2)
    r = fracture(pm, _pattern(12), FractureRequest([0.4, 0.0, 0.0], options=opts))
    _check_shapes(r, 32, 2)
    _check_fit(r, pm)
    # a budget too small for a shape to keep within its cell still holds (and covers)
    tiny = fracture(
        pm, _pattern(12), FractureRequest([0.4, 0.0, 0.0], options=FractureOptions(hull_vertices=8))
    )
    _check_shapes(tiny, 8, 128)
    report = collision_report(tiny.fragments, pm.volume)
    assert report["coverage_min"] is not None and report["coverage_min"] >= 0.999, report


def test_a_shape_never_leaves_its_cell() -> None:
    """Shapes of fragments cut from one cell lie within that cell (so neighbours share
    the cell's face plane and cannot interpenetrate)."""
    from cleave.engine.fracture import FractureStream

    pm = _mesh("torus")
    st = FractureStream(pm, _pattern(24), FractureRequest([0.4, 0.0, 0.05]))
    cells = st.cells
    size = float(np.max(pm.bounds[1] - pm.bounds[0]))
    for f in st.result().fragments:
        if f.remainder or f.merged_cells:
            continue
        rows = np.arange(cells.cell_face_offsets[f.cell], cells.cell_face_offsets[f.cell + 1])
        for h in f.hulls:
            d = h.vertices @ cells.face_normals[rows].T - cells.face_offsets[rows]
            assert d.max() <= 1e-9 * size


def test_repeated_fracture_uses_the_fragments_own_shapes() -> None:
    pm = _mesh("l-shape")
    first = fracture(pm, _pattern(8), FractureRequest([0.3, 0.3, 0.0]))
    parent = max(first.fragments, key=lambda f: f.volume)
    child = fracture(parent, _pattern(8, seed=5), FractureRequest(list(parent.center_of_mass)))
    assert sum(f.volume for f in child.fragments) == pytest.approx(parent.volume, rel=1e-9)
    _check_shapes(child, 64, 128)
    report = collision_report(child.fragments, parent.volume)
    assert report["coverage_min"] is not None and report["coverage_min"] >= 0.999, report
    assert report["overlap"] <= 0.01, report


def test_shapes_are_deterministic() -> None:
    pm = _mesh("torus")
    a = fracture(pm, _pattern(24), FractureRequest([0.4, 0.0, 0.05]))
    b = fracture(pm, _pattern(24), FractureRequest([0.4, 0.0, 0.05]))
    assert a.to_glb() == b.to_glb()


@pytest.mark.slow  # the full bunny at 200 cells: 35 s
@pytest.mark.parametrize("radius", [None, 0.03])
def test_bunny_meets_the_fit_targets(radius: float | None) -> None:
    """The issue's figures on the bunny (full ``uniform-200`` at ``0,0.1,0``, and local
    with radius 0.03): median excess ≤ 10 %, p90 ≤ 30 %, remainders ≤ 15 %, every
    fragment ≥ 99.9 % covered, overlap ≤ 1 %."""
    pm = _mesh("stanford-bunny")
    r = fracture(
        pm, cleave_patterns.build("uniform-200"), FractureRequest([0.0, 0.1, 0.0], radius=radius)
    )
    _check_shapes(r, 64, 128)
    report = _check_fit(r, pm)
    if radius is None:
        assert report["excess_median"] is not None and report["excess_median"] <= 0.10, report
        assert report["excess_p90"] is not None and report["excess_p90"] <= 0.30, report
    else:
        remainder = report["remainder_excess_max"]
        assert remainder is not None and remainder <= 0.15, report
