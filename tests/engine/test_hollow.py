"""Fracture of hollow and nested shells (built in ``tests/prep/test_hollow.py``): closed,
consistently oriented fragments with exact volumes, empty cavities, caps with holes
where a cut crosses a cavity, and the mass and inertia of the hollow body."""

from __future__ import annotations

from functools import cache
from typing import Any

import manifold3d as m3
import numpy as np
import pytest
import trimesh

import cleave_patterns
from cleave.engine import (
    FractureOptions,
    FractureRequest,
    FractureResult,
    as_source,
    fracture,
    fracture_stream,
)
from cleave.engine.physics.bodies import mass_properties
from cleave.prep import topology as topo
from cleave.prep.model import PreparedMesh, SurfaceMesh
from cleave_patterns import Pattern
from cleave_patterns.pattern import PatternSpec, generate
from tests.prep.test_hollow import (
    BOX_VOLUME,
    CAVITY_HI,
    CAVITY_LO,
    Mesh,
    box,
    combine,
    hollow_box,
    hollow_sphere,
    mesh_volume,
    nested_shells,
    prepare,
    sphere,
    winding,
)

RNG_SEED = 11


@cache
def _prepared(name: str) -> PreparedMesh:
    return prepare(SHAPES[name][0]())


def _ball_points(centre: tuple[float, ...], r0: float, r1: float, count: int) -> np.ndarray:
    """Random points at distances in (r0, r1) from ``centre``."""
    rng = np.random.default_rng(RNG_SEED)
    d = rng.normal(size=(count, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return np.asarray(centre) + d * rng.uniform(r0, r1, (count, 1))


def _box_points(lo: tuple[float, ...], hi: tuple[float, ...], count: int) -> np.ndarray:
    rng = np.random.default_rng(RNG_SEED)
    return rng.uniform(lo, hi, (count, 3))


def _sphere_probes() -> tuple[np.ndarray, np.ndarray]:
    return _ball_points((0, 0, 0), 0.0, 0.55, 40), _ball_points((0, 0, 0), 0.66, 0.95, 40)


def _box_probes() -> tuple[np.ndarray, np.ndarray]:
    lo, hi = np.asarray(CAVITY_LO), np.asarray(CAVITY_HI)
    cavity = _box_points(tuple(lo + 0.02), tuple(hi - 0.02), 40)
    wall = _box_points((-0.95, -0.95, -0.95), (0.95, 0.95, 0.95), 200)
    clear = np.any((wall < lo - 0.02) | (wall > hi + 0.02), axis=1)
    return cavity, wall[clear][:40]


def _nested_probes() -> tuple[np.ndarray, np.ndarray]:
    void = _ball_points((0, 0, 0), 0.0, 0.68, 200)
    void = void[np.linalg.norm(void - [0.1, 0.05, 0], axis=1) > 0.42][:40]
    solid = np.concatenate(
        [_ball_points((0, 0, 0), 0.72, 0.97, 20), _ball_points((0.1, 0.05, 0), 0.0, 0.38, 20)]
    )
    return void, solid


#: name: (builder, (points in a cavity, points in the solid), a point on the surface)
SHAPES = {
    "sphere": (hollow_sphere, _sphere_probes, (0.0, 0.28, 0.96)),
    "box": (hollow_box, _box_probes, (0.3, 0.1, 1.0)),
    "nested": (nested_shells, _nested_probes, (0.6, 0.0, 0.8)),
}


def _small_pattern() -> Pattern:
    return generate(PatternSpec.create("uniform", 24, 5))


def _halves() -> Pattern:
    """Two cells split by the pattern plane z = 0 (through the impact point)."""
    return generate(PatternSpec.create("points", None, 0, points=[[0, 0, -0.5], [0, 0, 0.5]]))


PATTERNS = {"uniform-200": lambda: cleave_patterns.build("uniform-200"), "small": _small_pattern}


def _manifold(mesh: SurfaceMesh) -> Any:
    return m3.Manifold(
        m3.Mesh64(
            np.array(mesh.positions, dtype=np.float64, order="C"),
            np.array(mesh.triangles, dtype=np.uint64, order="C"),
        )
    )


def check_fragments(result: FractureResult, pm: PreparedMesh, expected_volume: float) -> None:
    """Every fragment closed, consistently oriented (manifold3d accepts it), of positive
    volume; the volumes add up to the mesh's, which is ``expected_volume``."""
    for f in result.fragments:
        s = f.mesh
        table = topo.edge_table(s.triangles)
        assert (table.counts == 2).all(), f.id
        flips, conflicts = topo.orientation_flips(s.triangles, table)
        assert conflicts == 0 and not flips.any(), f.id
        man = _manifold(s)
        assert man.status() == m3.Error.NoError, f.id
        assert f.volume > 0
        assert man.volume() == pytest.approx(f.volume, rel=1e-9)
    total = sum(f.volume for f in result.fragments)
    assert total == pytest.approx(as_source(pm).volume, rel=1e-9)
    assert total == pytest.approx(expected_volume, rel=1e-6)


def check_cavity_empty(result: FractureResult, cavity: np.ndarray, solid: np.ndarray) -> None:
    """Points in a cavity lie in no fragment; points in the solid in exactly one."""
    in_cavity = np.zeros(len(cavity))
    in_solid = np.zeros(len(solid))
    for f in result.fragments:
        mesh = (np.asarray(f.mesh.positions), np.asarray(f.mesh.triangles, np.int64))
        in_cavity += winding(mesh, cavity)
        in_solid += winding(mesh, solid)
    np.testing.assert_allclose(in_cavity, 0.0, atol=1e-6)
    np.testing.assert_allclose(in_solid, 1.0, atol=1e-6)


def _run(name: str, pattern: Pattern, local: bool, kernel: str = "auto") -> FractureResult:
    """A full fracture (the pattern covers the mesh) or a local one (radius 0.9, a
    pattern of half-size 1) at the shape's surface point."""
    pm = _prepared(name)
    impact = SHAPES[name][2]
    radius, scale = (0.9, 1.0) if local else (None, 2.5)
    return fracture(
        pm, pattern, FractureRequest(impact, None, radius, scale, 3, FractureOptions(kernel=kernel))
    )


@pytest.mark.parametrize("local", [False, True], ids=["full", "local"])
@pytest.mark.parametrize("pattern", list(PATTERNS))
@pytest.mark.parametrize("name", list(SHAPES))
def test_hollow_meshes_fracture_into_closed_exact_fragments(
    name: str, pattern: str, local: bool
) -> None:
    pm = _prepared(name)
    result = _run(name, PATTERNS[pattern](), local)
    assert not result.fallback  # the fast kernel cuts hollow meshes itself
    assert len(result.fragments) > (2 if local else 5)
    assert any(f.remainder for f in result.fragments) == local
    expected = BOX_VOLUME if name == "box" else mesh_volume(SHAPES[name][0]())
    check_fragments(result, pm, expected)
    cavity, solid = SHAPES[name][1]()
    check_cavity_empty(result, cavity, solid)


@pytest.mark.parametrize("name", list(SHAPES))
def test_fast_and_manifold_kernels_agree_on_hollow_meshes(name: str) -> None:
    fast = _run(name, _small_pattern(), False)
    ref = _run(name, _small_pattern(), False, kernel="manifold")
    assert not fast.fallback

    def per_cell(r: FractureResult) -> dict[int, float]:
        out: dict[int, float] = {}
        for f in r.fragments:
            out[f.cell] = out.get(f.cell, 0.0) + f.volume
        return out

    a, b = per_cell(fast), per_cell(ref)
    assert a.keys() == b.keys()
    for c in a:
        assert a[c] == pytest.approx(b[c], rel=1e-9, abs=1e-12)
    check_fragments(ref, _prepared(name), sum(a.values()))
    check_cavity_empty(ref, *SHAPES[name][1]())


@pytest.mark.parametrize("kernel", ["auto", "manifold"])
def test_local_fracture_keeps_the_cavity_inside_the_remainder(kernel: str) -> None:
    # small cells near the surface: the cavity (0.4 below it) is left whole
    pm = _prepared("sphere")
    pattern = cleave_patterns.build("uniform-200")
    opts = FractureOptions(kernel=kernel)
    result = fracture(pm, pattern, FractureRequest(SHAPES["sphere"][2], None, 0.2, 0.5, 3, opts))
    assert not result.fallback and len(result.fragments) > 2
    rest = [f for f in result.fragments if f.remainder]
    assert len(rest) == 1
    parts = _manifold(rest[0].mesh).decompose()
    volumes = np.array([p.volume() for p in parts])
    # the cavity, whole, inside the remainder (besides it only tiny islands merged into
    # the remainder and, from manifold3d's booleans, slivers of no volume)
    inner = mesh_volume(sphere((0, 0, 0), 0.6, False))
    hollow = volumes[volumes < -1e-12]
    assert len(hollow) == 1 and hollow[0] == pytest.approx(-inner, rel=1e-9)


def _cap_loops(mesh: SurfaceMesh, normal: tuple[float, float, float], offset: float) -> list[int]:
    """The cut triangles in the plane ``normal · x = offset``: for each connected part,
    its number of boundary loops (2: a cap with a hole)."""
    pos = np.asarray(mesh.positions)
    tri = np.asarray(mesh.triangles, np.int64)
    on = np.abs(pos[tri] @ np.asarray(normal) - offset).max(axis=1) < 1e-9
    tri = tri[on & np.asarray(mesh.generated)]
    count, labels = topo.bodies(tri, len(pos))
    return [len(topo.boundary_loops(tri[labels == k])) for k in range(count)]


def _cap_area(mesh: SurfaceMesh, normal: tuple[float, float, float], offset: float) -> float:
    pos = np.asarray(mesh.positions)
    c = pos[np.asarray(mesh.triangles, np.int64)]
    on = np.abs(c @ np.asarray(normal) - offset).max(axis=1) < 1e-9
    c = c[on & np.asarray(mesh.generated)]
    return float(np.linalg.norm(np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]), axis=1).sum() / 2)


@pytest.mark.parametrize("kernel", ["auto", "manifold"])
def test_a_cut_through_the_cavity_leaves_caps_with_holes(kernel: str) -> None:
    # the plane z = 0.05 through the box's cavity: each half's cap is the box's section
    # (2 x 2) minus the cavity's (0.5 x 0.7), an annulus
    pm = _prepared("box")
    impact = (0.35, -0.15, 0.05)
    r = fracture(
        pm,
        _halves(),
        FractureRequest(impact, (0, 0, 1), None, 3.0, 0, FractureOptions(kernel=kernel)),
    )
    assert not r.fallback
    assert len(r.fragments) == 2
    lower, upper = sorted(r.fragments, key=lambda f: f.center_of_mass[2])
    cavity_section = 0.5 * 0.7
    assert lower.volume == pytest.approx(4 * 1.05 - cavity_section * 0.35, rel=1e-12)
    assert upper.volume == pytest.approx(4 * 0.95 - cavity_section * 0.35, rel=1e-12)
    for f in (lower, upper):
        assert f.interior_area == pytest.approx(4 - cavity_section, rel=1e-12)
        assert _cap_loops(f.mesh, (0, 0, 1), 0.05) == [2]  # one cap: outer loop and a hole
        assert _cap_area(f.mesh, (0, 0, 1), 0.05) == pytest.approx(4 - cavity_section, rel=1e-12)
        assert len(_manifold(f.mesh).decompose()) == 1
    check_fragments(r, pm, BOX_VOLUME)
    check_cavity_empty(r, *_box_probes())


def test_a_cut_through_the_spherical_cavity_leaves_annular_caps() -> None:
    pm = _prepared("sphere")
    r = fracture(pm, _halves(), FractureRequest((0.1, 0.0, 0.2), (0.3, 0.2, 1.0), None, 2.5, 1))
    assert not r.fallback and len(r.fragments) == 2
    normal = np.array([0.3, 0.2, 1.0]) / np.linalg.norm([0.3, 0.2, 1.0])
    offset = float(normal @ [0.1, 0.0, 0.2])
    for f in r.fragments:
        assert _cap_loops(f.mesh, tuple(normal), offset) == [2]
    check_fragments(r, pm, mesh_volume(hollow_sphere()))
    check_cavity_empty(r, *_sphere_probes())


@pytest.mark.parametrize("kernel", ["auto", "manifold"])
def test_a_cut_face_inside_the_wall_around_a_cavity_is_a_cap_with_a_hole(kernel: str) -> None:
    # a small cavity (side 0.2) in the box; two cells of half-size 0.4 around it, split
    # by z = 0.03: their common face lies in the wall all round and the cavity crosses
    # it inside, so the face's own polygon is the cap's outer loop. The rest of the box
    # is the remainder, hollowed by the cells' cube.
    lo, hi = (0.1, 0.0, -0.1), (0.3, 0.2, 0.1)
    pm = prepare(combine(box((-1, -1, -1), (1, 1, 1), False), box(lo, hi, True)))
    impact = (0.2, 0.1, 0.03)
    opts = FractureOptions(kernel=kernel, min_volume=0.0)
    r = fracture(pm, _halves(), FractureRequest(impact, (0, 0, 1), None, 0.4, 0, opts))
    assert not r.fallback
    cells = sorted((f for f in r.fragments if not f.remainder), key=lambda f: f.center_of_mass[2])
    rest = [f for f in r.fragments if f.remainder]
    assert len(cells) == 2 and len(rest) == 1
    cavity_below, cavity_above = 0.04 * 0.13, 0.04 * 0.07
    assert cells[0].volume == pytest.approx(0.256 - cavity_below, rel=1e-12)
    assert cells[1].volume == pytest.approx(0.256 - cavity_above, rel=1e-12)
    assert rest[0].volume == pytest.approx(8 - 0.512, rel=1e-12)
    for f in cells:
        assert _cap_loops(f.mesh, (0, 0, 1), 0.03) == [2]
        assert _cap_area(f.mesh, (0, 0, 1), 0.03) == pytest.approx(0.64 - 0.04, rel=1e-12)
    assert len(_manifold(rest[0].mesh).decompose()) == 2
    check_fragments(r, pm, 8 - 0.008)
    check_cavity_empty(
        r, _box_points(lo, hi, 20), _box_points((-0.9, -0.9, 0.5), (0.9, 0.9, 0.9), 20)
    )


def _trimesh_mass(mesh: Mesh, density: float) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass and inertia (about it) by trimesh (an independent code)."""
    t = trimesh.Trimesh(*mesh, process=False)
    t.density = density
    return float(t.mass), np.asarray(t.center_mass), np.asarray(t.moment_inertia)


def _combined(result: FractureResult) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass and inertia of all fragments together (parallel axes)."""
    masses = np.array([f.mass for f in result.fragments])
    coms = np.array([f.center_of_mass for f in result.fragments])
    mass = float(masses.sum())
    com = (masses[:, None] * coms).sum(axis=0) / mass
    inertia = np.zeros((3, 3))
    for f in result.fragments:
        d = np.asarray(f.center_of_mass) - com
        inertia += np.asarray(f.inertia) + f.mass * (d @ d * np.eye(3) - np.outer(d, d))
    return mass, com, inertia


@pytest.mark.parametrize("local", [False, True], ids=["full", "local"])
def test_mass_and_inertia_of_the_hollow_sphere(local: bool) -> None:
    density = 1000.0
    pm = _prepared("sphere")
    src = as_source(pm)
    body = mass_properties(src.surface.positions, src.surface.triangles, density)
    # the polyhedral integrals of the hollow mesh = outer solid minus the cavity's solid
    m_out, c_out, i_out = _trimesh_mass(sphere((0, 0, 0), 1.0, False), density)
    m_in, c_in, i_in = _trimesh_mass(sphere((0, 0, 0), 0.6, False), density)
    np.testing.assert_allclose([c_out, c_in], 0.0, atol=1e-12)  # so inertias subtract
    assert body.mass == pytest.approx(m_out - m_in, rel=1e-9)
    np.testing.assert_allclose(body.center_of_mass, 0.0, atol=1e-9)
    np.testing.assert_allclose(body.inertia, i_out - i_in, rtol=1e-9, atol=1e-9 * i_out[0, 0])
    # ... and the analytic sphere shell, up to the icosphere's discretisation (~1.5 %)
    big, small = 1.0, 0.6
    mass = density * 4 / 3 * np.pi * (big**3 - small**3)
    moment = 0.4 * mass * (big**5 - small**5) / (big**3 - small**3)
    assert body.mass == pytest.approx(mass, rel=0.03)
    np.testing.assert_allclose(np.diag(body.inertia), moment, rtol=0.05)
    # the fragments together are the hollow body
    pattern = cleave_patterns.build("uniform-200")
    r = _run("sphere", pattern, local)
    mass_f, com_f, inertia_f = _combined(r)
    assert mass_f == pytest.approx(body.mass, rel=1e-9)
    np.testing.assert_allclose(com_f, body.center_of_mass, atol=1e-9)
    np.testing.assert_allclose(inertia_f, body.inertia, rtol=1e-9, atol=1e-9 * moment)


def test_fracture_stream_of_a_hollow_mesh_is_deterministic() -> None:
    pm = _prepared("nested")
    req = FractureRequest(SHAPES["nested"][2], None, None, 2.5, 2)
    a = [f.mesh.positions.tobytes() for f in fracture_stream(pm, _small_pattern(), req).fragments()]
    b = [f.mesh.positions.tobytes() for f in fracture_stream(pm, _small_pattern(), req).fragments()]
    assert a == b
