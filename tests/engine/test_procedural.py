"""The engine's invariants on shapes this test builds, so that a checkout without the
real meshes still exercises the fast path, islands and local fracture (caps with holes
and cavities: tests/engine/test_hollow.py; collision shapes: tests/engine/test_collision.py).

Each fracture must stay on the fast kernel (no fallback) and give closed fragments in
one piece whose volumes and exterior area add up to the mesh's, each inside its cells,
with every cut face on a cell plane."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
import trimesh

import cleave_patterns
from cleave.engine import FractureRequest, FractureResult, fracture_stream
from cleave.engine.fracture import FractureStream
from cleave.prep import prepare_mesh
from cleave.prep.model import PreparedMesh
from cleave_patterns import Pattern, PatternSpec
from tests.engine.conftest import centre, covering_scale
from tests.engine.invariants import (
    check_closed,
    check_in_cells,
    check_interior_faces,
    check_volume_and_area,
)
from tests.prep.conftest import CHEAP


def _box(extents: tuple[float, float, float], at: tuple[float, float, float]) -> trimesh.Trimesh:
    return trimesh.creation.box(extents, trimesh.transformations.translation_matrix(at))


def _u_shape() -> trimesh.Trimesh:
    """A base bar (z in [0, 0.4]) with two prongs up to z = 1.4 at x = +-0.8."""
    parts = [_box((2.0, 0.4, 0.4), (0, 0, 0.2))]
    parts += [_box((0.4, 0.4, 1.0), (x, 0, 0.9)) for x in (-0.8, 0.8)]
    return trimesh.boolean.union(parts, engine="manifold")


BUILDERS = {
    "sphere": lambda: trimesh.creation.icosphere(subdivisions=3, radius=0.5),
    "torus": lambda: trimesh.creation.torus(0.4, 0.15, major_sections=48, minor_sections=24),
    "u-shape": _u_shape,
}


@cache
def shape(name: str) -> PreparedMesh:
    text = BUILDERS[name]().export(file_type="obj")
    assert isinstance(text, str)
    return prepare_mesh(text.encode(), f"{name}.obj", CHEAP)


def _halves() -> Pattern:
    """Two cells split by the pattern plane z = 0 (through the impact point)."""
    return cleave_patterns.generate(
        PatternSpec.create("points", None, 0, points=[[0, 0, -0.5], [0, 0, 0.5]])
    )


def _check(stream: FractureStream, pm: PreparedMesh) -> FractureResult:
    result = stream.result()
    assert result.fallback is None, result.fallback
    check_closed(result)
    check_volume_and_area(result, pm)
    check_in_cells(stream, result)
    check_interior_faces(stream, result)
    return result


@pytest.mark.parametrize("pattern", ["uniform-64", "glass", "bricks"])
@pytest.mark.parametrize("name", sorted(BUILDERS))
def test_full_fracture_keeps_every_invariant(name: str, pattern: str) -> None:
    pm = shape(name)
    stream = fracture_stream(
        pm,
        cleave_patterns.build(pattern),
        FractureRequest(centre(pm), (0.3, -0.2, 1.0), None, covering_scale(pm), 3),
    )
    result = _check(stream, pm)
    assert len(result.fragments) > 5
    assert all(f.cell >= 0 for f in result.fragments)  # the pattern covers the mesh


@pytest.mark.parametrize("name", sorted(BUILDERS))
def test_local_fracture_keeps_every_invariant(name: str) -> None:
    pm = shape(name)
    lo, hi = pm.bounds
    size = float(np.linalg.norm(hi - lo))
    impact = [float(x) for x in lo + [0.5, 0.5, 0.0] * (hi - lo)]  # the middle of the bottom
    stream = fracture_stream(
        pm,
        cleave_patterns.build("uniform-200"),
        FractureRequest(impact, (0, 0, 1), 0.25 * size, size, 1),
    )
    result = _check(stream, pm)
    broken = [f for f in result.fragments if f.cell >= 0]
    remainder = [f for f in result.fragments if f.cell < 0]
    assert broken and remainder, "a local fracture breaks some cells and keeps the rest"


def test_a_cell_across_the_gap_gives_one_fragment_per_island() -> None:
    """The plane z = 0.9 parts the U: the lower cell holds the base and the prongs' feet
    (one piece), the upper cell the two prong tops (two islands of one cell)."""
    pm = shape("u-shape")
    stream = fracture_stream(
        pm, _halves(), FractureRequest((0.0, 0.0, 0.9), (0, 0, 1), None, 3.0, 0)
    )
    result = _check(stream, pm)
    by_cell: dict[int, list[int]] = {}
    for f in result.fragments:
        by_cell.setdefault(f.cell, []).append(f.island)
    assert sorted(len(islands) for islands in by_cell.values()) == [1, 2]
    for islands in by_cell.values():
        assert sorted(islands) == list(range(len(islands)))
    top = next(c for c, islands in by_cell.items() if len(islands) == 2)
    tops = [f for f in result.fragments if f.cell == top]
    assert [f.volume for f in tops] == pytest.approx([0.4 * 0.4 * 0.5] * 2, rel=1e-6)
