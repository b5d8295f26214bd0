"""Hollow and nested shells through preparation: orientation by nesting, cavities kept
by repair, union and decomposition (shells built here, no shared meshes needed).

The builders (``sphere``, ``box``, ``combine``, ``obj``, the named shapes) are also
used by ``tests/engine/test_hollow.py``.
"""

from __future__ import annotations

from typing import Any

import manifold3d
import numpy as np
import pytest
import trimesh

from cleave.prep import DecomposeParams, PrepareParams, decompose, diagnose, load_mesh, repair
from cleave.prep import prepare_mesh as _prepare
from cleave.prep import topology as topo
from cleave.prep.model import PreparedMesh
from cleave.prep.nesting import inside_closed, nesting, solid_parts
from cleave.prep.union import manifold_status, to_manifold

Mesh = tuple[np.ndarray, np.ndarray]
CHEAP = PrepareParams(decomposition=DecomposeParams(max_pieces=8, tolerance=0.25))


# ---------------------------------------------------------------- builders


def sphere(centre: tuple[float, float, float], radius: float, inward: bool, sub: int = 3) -> Mesh:
    """An icosphere shell, outward-wound or (``inward``) facing its centre."""
    s = trimesh.creation.icosphere(subdivisions=sub, radius=radius)
    tri = np.asarray(s.faces, np.int64)
    return np.asarray(s.vertices) + np.asarray(centre), tri[:, ::-1] if inward else tri


def box(lo: tuple[float, float, float], hi: tuple[float, float, float], inward: bool) -> Mesh:
    """An axis-aligned box shell (12 triangles)."""
    lo_, hi_ = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    b = trimesh.creation.box(extents=hi_ - lo_)
    pos = np.asarray(b.vertices) + 0.5 * (lo_ + hi_)
    tri = np.asarray(b.faces, np.int64)
    assert topo.signed_volume(pos, tri) > 0
    return pos, tri[:, ::-1] if inward else tri


def combine(*shells: Mesh) -> Mesh:
    """The shells as one indexed mesh."""
    offsets = np.cumsum([0] + [len(p) for p, _ in shells])
    pos = np.concatenate([p for p, _ in shells])
    tri = np.concatenate([t + o for (_, t), o in zip(shells, offsets, strict=False)])
    return pos, tri


def obj(mesh: Mesh) -> bytes:
    """OBJ bytes of an indexed mesh (positions written exactly)."""
    pos, tri = mesh
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in pos.tolist()]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in tri.tolist()]
    return ("\n".join(lines) + "\n").encode()


def hollow_sphere(sub: int = 3) -> Mesh:
    """A unit sphere with a concentric cavity of radius 0.6."""
    return combine(sphere((0, 0, 0), 1.0, False, sub), sphere((0, 0, 0), 0.6, True, sub))


#: The box [-1, 1]^3 with the cavity [CAVITY_LO, CAVITY_HI] off its centre.
CAVITY_LO, CAVITY_HI = (0.1, -0.5, -0.3), (0.6, 0.2, 0.4)
BOX_VOLUME = 8.0 - 0.5 * 0.7 * 0.7


def hollow_box() -> Mesh:
    """The box [-1, 1]^3 with an off-centre box cavity (volume :data:`BOX_VOLUME`)."""
    return combine(box((-1, -1, -1), (1, 1, 1), False), box(CAVITY_LO, CAVITY_HI, True))


def nested_shells() -> Mesh:
    """Solid, void, solid: a unit sphere, a cavity of radius 0.7, a ball of radius 0.4
    in it (off centre, not touching the cavity wall)."""
    return combine(
        sphere((0, 0, 0), 1.0, False),
        sphere((0, 0, 0), 0.7, True),
        sphere((0.1, 0.05, 0), 0.4, False),
    )


def solid(mesh: Mesh) -> Any:
    """The mesh as a manifold3d ``Manifold``."""
    return to_manifold(*mesh)


def prepare(mesh: Mesh, params: PrepareParams = CHEAP) -> PreparedMesh:
    """The mesh prepared from its OBJ bytes."""
    return _prepare(obj(mesh), "shape.obj", params)


def flipped(mesh: Mesh, rows: slice | None = None) -> Mesh:
    """The mesh with the triangles ``rows`` (default: all) reversed."""
    pos, tri = mesh
    tri = tri.copy()
    rows = slice(None) if rows is None else rows
    tri[rows] = tri[rows, ::-1]
    return pos, tri


def mesh_volume(mesh: Mesh) -> float:
    """Signed volume of an indexed mesh."""
    return topo.signed_volume(*mesh)


def winding(mesh: Mesh, points: np.ndarray) -> np.ndarray:
    """Generalised winding number of each point (solid angles, Van Oosterom–Strackee):
    an independent check of inside/outside, 1 inside solid, 0 outside or in a cavity."""
    pos, tri = mesh
    p = pos[tri][None, :, :, :] - points[:, None, None, :]  # (n, T, 3, 3)
    a, b, c = p[..., 0, :], p[..., 1, :], p[..., 2, :]
    la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
    det = np.einsum("ntk,ntk->nt", a, np.cross(b, c))
    div = (
        la * lb * lc
        + np.einsum("ntk,ntk->nt", a, b) * lc
        + np.einsum("ntk,ntk->nt", b, c) * la
        + np.einsum("ntk,ntk->nt", c, a) * lb
    )
    return np.asarray(2 * np.arctan2(det, div).sum(axis=1) / (4 * np.pi))


# ---------------------------------------------------------------- nesting itself


def test_ray_parity_matches_the_winding_number_over_all_shells() -> None:
    mesh = combine(sphere((0, 0, 0), 1.0, False, 2), sphere((0.2, 0.1, 0.0), 0.5, True, 2))
    rng = np.random.default_rng(4)
    points = rng.uniform(-1.1, 1.1, (3000, 3))
    w = winding(mesh, points)
    clear = np.abs(w - np.round(w)) < 0.2  # not on a surface
    assert clear.mean() > 0.95
    got = inside_closed(*mesh, points)
    np.testing.assert_array_equal(got[clear], np.round(w[clear]) == 1)
    assert 0.2 < got.mean() < 0.6


def test_ray_parity_through_edges_and_vertices_counts_once() -> None:
    # the box's faces are split by diagonals; rays along +x through the grid below hit
    # face diagonals, edges and vertices of the far face exactly
    pos, tri = box((-1, -1, -1), (1, 1, 1), False)
    axis = np.linspace(-0.75, 0.75, 7)
    grid = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)
    assert inside_closed(pos, tri, grid).all()
    outside = grid + np.array([3.0, 0.0, 0.0])
    assert not inside_closed(pos, tri, outside).any()
    behind = grid - np.array([3.0, 0.0, 0.0])  # the ray crosses both x faces
    assert not inside_closed(pos, tri, behind).any()


def test_nesting_depths_parents_and_unresolved_pairs() -> None:
    a = sphere((0, 0, 0), 1.0, False, 2)
    b = sphere((0, 0, 0), 0.7, True, 2)
    c = sphere((0.1, 0, 0), 0.4, False, 2)
    apart = sphere((3, 0, 0), 0.5, False, 2)
    crossing = sphere((0.9, 0, 0), 0.3, False, 2)
    nest = nesting([a, b, c, apart])
    assert nest is not None
    assert nest.depth.tolist() == [0, 1, 2, 0]
    assert nest.parent.tolist() == [-1, 0, 1, -1]
    assert nest.outward.tolist() == [True, False, True, True]
    assert nest.unresolved == 0
    crossed = nesting([a, crossing])
    assert crossed is not None and crossed.unresolved == 1 and crossed.depth.tolist() == [0, 0]


def test_solid_parts_keep_the_cavity_in_its_part() -> None:
    mesh = nested_shells()
    man = solid(mesh)
    parts = solid_parts(man)
    assert len(man.decompose()) == 3  # manifold3d alone: outer, cavity (negative), ball
    assert sorted(round(p.volume(), 9) for p in parts) == sorted(
        round(v, 9)
        for v in (
            mesh_volume(sphere((0, 0, 0), 1.0, False)) - mesh_volume(sphere((0, 0, 0), 0.7, False)),
            mesh_volume(sphere((0.1, 0.05, 0), 0.4, False)),
        )
    )


# ---------------------------------------------------------------- repair policy


@pytest.mark.parametrize(
    ("name", "build", "shells", "cavities"),
    [
        ("sphere with a cavity", hollow_sphere, 2, 1),
        ("box with an off-centre cavity", hollow_box, 2, 1),
        ("solid, void, solid", nested_shells, 3, 1),
    ],
)
def test_valid_hollow_meshes_are_used_as_is(
    name: str, build: object, shells: int, cavities: int
) -> None:
    mesh = build()  # type: ignore[operator]
    raw = load_mesh(obj(mesh), "shape.obj")
    report = diagnose(raw)
    assert report["closed"] and report["winding_consistent"] and report["preparable"], name
    assert report["plan"][0] == "none: closed 2-manifold, used as is"
    assert any(line.startswith("note: cavities kept hollow") for line in report["plan"][1:])
    assert (report["shells"], report["cavities"]) == (shells, cavities)
    p = prepare(mesh)
    assert p.repairs == ()
    np.testing.assert_array_equal(p.surface.positions, raw.positions)
    np.testing.assert_array_equal(p.surface.triangles, raw.triangles)
    assert p.volume == pytest.approx(mesh_volume(mesh), rel=1e-12)
    assert manifold_status(p.surface.positions, p.surface.triangles) == "NoError"


def test_box_cavity_volume_is_exact() -> None:
    p = prepare(hollow_box())
    assert p.volume == pytest.approx(BOX_VOLUME, rel=1e-12)


def test_an_inside_out_single_shell_is_still_flipped() -> None:
    mesh = sphere((0, 0, 0), 1.0, True)
    r = repair(load_mesh(obj(mesh), "shape.obj"))
    assert r.repairs == ["turned 1 inside-out parts outward"]
    assert r.volume == pytest.approx(-mesh_volume(mesh), rel=1e-12)
    assert (r.shells, r.cavities) == (1, 0)


def test_an_inside_out_outer_shell_around_a_correct_cavity_is_flipped_alone() -> None:
    good = hollow_sphere()
    outer_rows = slice(0, 1280)
    r = repair(load_mesh(obj(flipped(good, outer_rows)), "shape.obj"))
    assert r.repairs == ["turned 1 inside-out parts outward"]
    assert r.volume == pytest.approx(mesh_volume(good), rel=1e-12)
    assert (r.shells, r.cavities) == (2, 1)
    assert manifold_status(r.positions, r.triangles) == "NoError"
    # the cavity's triangles keep the file's (inward) winding
    cavity = good[0][good[1][1280:]]
    keys = {tuple(np.round(c, 12).ravel()) for c in cavity}
    kept = r.positions[r.triangles]
    assert sum(tuple(np.round(c, 12).ravel()) in keys for c in kept) == 1280


def test_a_wholly_inside_out_hollow_mesh_is_turned_right() -> None:
    good = hollow_box()
    r = repair(load_mesh(obj(flipped(good)), "shape.obj"))
    assert "turned 1 inside-out parts outward" in r.repairs
    assert any("cavity shells inward" in x for x in r.repairs)
    assert r.volume == pytest.approx(BOX_VOLUME, rel=1e-12)
    assert (r.shells, r.cavities) == (2, 1)


def test_an_outward_shell_inside_another_becomes_a_cavity() -> None:
    mesh = combine(box((-1, -1, -1), (1, 1, 1), False), box(CAVITY_LO, CAVITY_HI, False))
    r = repair(load_mesh(obj(mesh), "shape.obj"))
    assert r.repairs == [
        "turned 1 inside-out cavity shells inward (each lies inside an odd number of "
        "shells, so it bounds a cavity)"
    ]
    assert r.volume == pytest.approx(BOX_VOLUME, rel=1e-12)


def _cavity_points(centre: np.ndarray, radius: float, count: int = 200) -> np.ndarray:
    rng = np.random.default_rng(7)
    d = rng.normal(size=(count, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return np.asarray(centre + d * radius * rng.uniform(0, 0.9, (count, 1)) ** (1 / 3))


def test_a_part_crossing_a_hollow_one_is_united_and_the_cavity_kept() -> None:
    outer, cavity = sphere((0, 0, 0), 1.0, False), sphere((0, 0, 0), 0.5, True)
    lump = sphere((1.0, 0, 0), 0.4, False)  # crosses the outer wall, not the cavity
    mesh = combine(outer, cavity, lump)
    r = repair(load_mesh(obj(mesh), "shape.obj"))
    assert r.repairs == ["united 3 overlapping parts into one volume (around 1 cavities)"]
    hollow = solid(outer) - solid(flipped(cavity))
    expected = (hollow + solid(lump)).volume()
    assert r.volume == pytest.approx(expected, rel=1e-9)
    assert (r.shells, r.cavities) == (2, 1)
    assert manifold_status(r.positions, r.triangles) == "NoError"
    assert not inside_closed(r.positions, r.triangles, _cavity_points(np.zeros(3), 0.5)).any()
    assert np.all(
        np.abs(winding((r.positions, r.triangles), _cavity_points(np.zeros(3), 0.5))) < 1e-6
    )


def test_crossing_cavities_are_united_into_one_cavity() -> None:
    outer = box((-1, -1, -1), (1, 1, 1), False)
    c1, c2 = box((-0.5, -0.5, -0.5), (0.2, 0.2, 0.2), True), box((0, 0, 0), (0.6, 0.6, 0.6), True)
    r = repair(load_mesh(obj(combine(outer, c1, c2)), "shape.obj"))
    assert any("united 3 overlapping parts" in x for x in r.repairs)
    expected = 8.0 - 0.7**3 - 0.6**3 + 0.2**3
    assert r.volume == pytest.approx(expected, rel=1e-12)
    assert (r.shells, r.cavities) == (2, 1)


# ---------------------------------------------------------------- decomposition


def test_decomposition_does_not_fill_the_cavity() -> None:
    mesh = hollow_sphere(sub=2)
    man = solid(mesh)
    pieces, report = decompose(man, DecomposeParams(max_pieces=32, tolerance=0.05))
    hulls = [manifold3d.Manifold.hull_points(p.vertices) for p in pieces]
    union = manifold3d.Manifold.batch_boolean(hulls, manifold3d.OpType.Add)
    total = man.volume()
    inside = (union ^ man).volume()
    cavity = solid(flipped(sphere((0, 0, 0), 0.6, True, 2)))
    covered = (union ^ cavity).volume() / cavity.volume()
    assert inside / total >= 1 - 1e-9  # the solid is covered: 100 %
    assert report["coverage"] == pytest.approx(inside / total, abs=1e-9)
    assert report["excess"] == pytest.approx((union.volume() - inside) / total, abs=1e-9)
    assert report["cavities"] == 1
    assert report["cavity_covered"] == pytest.approx(covered, abs=1e-9)
    # the hollow piece was split (one hull would fill the whole cavity)
    assert report["pieces"] > 8 and covered < 0.5


def test_decomposition_of_a_solid_reports_no_cavity() -> None:
    _pieces, report = decompose(
        to_manifold(*sphere((0, 0, 0), 1.0, False, 2)), DecomposeParams(max_pieces=4)
    )
    assert report["cavities"] == 0 and report["cavity_covered"] is None


def test_prepared_hollow_mesh_keeps_its_volume_and_its_cavity() -> None:
    mesh = nested_shells()
    p = prepare(mesh)
    assert p.volume == pytest.approx(mesh_volume(mesh), rel=1e-12)
    assert p.decomposition["coverage"] >= 1 - 1e-9
    assert p.decomposition["cavities"] == 1
    s = p.surface
    points = _cavity_points(np.zeros(3), 0.7)
    points = points[np.linalg.norm(points - [0.1, 0.05, 0], axis=1) > 0.45]
    assert not inside_closed(s.positions, s.triangles, points).any()
