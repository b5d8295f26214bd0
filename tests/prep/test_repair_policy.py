"""The repair policy on every shared mesh: diagnosis, outcome, validity, volume, attributes."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from cleave.errors import MeshError
from cleave.prep import diagnose, prepare_mesh
from cleave.prep import topology as topo
from cleave.prep.union import manifold_status
from tests.prep.conftest import CHEAP, CLOSED, FLAT, PREPARED, REPAIRED, mesh_bytes, prepared, raw


def _area(positions: np.ndarray, triangles: np.ndarray) -> float:
    p = positions[triangles]
    return float(np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum() / 2)


@pytest.mark.parametrize("name", CLOSED)
def test_closed_meshes_are_diagnosed_closed_and_used_as_is(name: str) -> None:
    report = diagnose(raw(name))
    assert report["closed"] and report["winding_consistent"] and report["preparable"]
    assert report["boundary_edges"] == 0 and report["non_manifold_edges"] == 0
    assert report["plan"][0] == "none: closed 2-manifold, used as is"
    p = prepared(name)
    assert p.repairs == ()
    assert not p.surface.generated.any()
    np.testing.assert_array_equal(p.surface.triangles, raw(name).triangles)
    np.testing.assert_array_equal(p.surface.positions, raw(name).positions)


@pytest.mark.parametrize("name", CLOSED)
def test_closed_meshes_keep_their_volume_within_1e_9(name: str) -> None:
    reference = trimesh.load(
        trimesh.util.wrap_as_stream(mesh_bytes(name)), file_type="obj", process=False
    )
    reference.merge_vertices(merge_tex=True, merge_norm=True)
    assert reference.is_watertight
    p = prepared(name)
    assert p.volume == pytest.approx(float(reference.volume), rel=1e-9)
    assert topo.signed_volume(p.surface.positions, p.surface.triangles) == pytest.approx(
        p.volume, rel=1e-12
    )


def test_spot_is_closed_only_after_welding_its_uv_seams() -> None:
    r = raw("spot")
    assert r.file_vertices > len(r.positions)  # seams split vertices in the file
    assert r.corner_uvs is not None
    p = prepared("spot")
    file_mesh = trimesh.load(
        trimesh.util.wrap_as_stream(mesh_bytes("spot")), file_type="obj", process=False
    )
    # the file's own vertex split is open; the welded surface is closed and keeps the UVs
    assert not file_mesh.is_watertight
    assert p.surface.corner_uvs is not None
    expected = np.asarray(file_mesh.visual.uv)[np.asarray(file_mesh.faces)]
    np.testing.assert_allclose(p.surface.corner_uvs, expected, atol=1e-7)


def test_bunny_has_five_boundary_loops_filled_and_marked_generated() -> None:
    report = diagnose(raw("stanford-bunny"))
    assert report["boundary_loops"] == 5 and not report["closed"]
    assert report["non_manifold_edges"] == 0 and report["bodies"] == 1
    p = prepared("stanford-bunny")
    assert any("filled 5 holes" in r for r in p.repairs)
    gen = p.surface.generated
    assert 0 < gen.sum() < 0.01 * len(gen)
    # every original triangle survives as visible surface, with its corner attributes
    r = raw("stanford-bunny")
    assert (~gen).sum() == len(r.triangles)
    s = p.surface
    np.testing.assert_array_equal(s.positions[s.triangles[~gen]], r.positions[r.triangles])
    np.testing.assert_array_equal(s.corner_normals[~gen], r.corner_normals)
    np.testing.assert_array_equal(s.materials[~gen], r.materials)
    assert (p.surface.materials[gen] >= 0).all()


def test_teapot_holes_filled_and_parts_united() -> None:
    report = diagnose(raw("teapot"))
    assert not report["closed"] and report["boundary_loops"] > 0 and report["bodies"] >= 3
    p = prepared("teapot")
    assert any("filled" in r for r in p.repairs) and any("united" in r for r in p.repairs)


def test_suzanne_non_manifold_edge_and_eyes_are_made_valid() -> None:
    report = diagnose(raw("suzanne"))
    assert report["non_manifold_edges"] == 1 and report["bodies"] == 3
    assert report["file_parts"] == 3  # head and two eyes
    p = prepared("suzanne")
    assert any("non-manifold" in r for r in p.repairs)
    assert any("united" in r for r in p.repairs)


def test_beetle_several_bodies_are_made_valid() -> None:
    report = diagnose(raw("beetle"))
    assert report["sheets"] >= 32 and report["non_manifold_edges"] == 47
    # separate in the file (by normal seams; trimesh, merging within 1e-8, counts 32) ...
    assert report["file_parts"] == 33
    # ... but touching along non-manifold edges once welded by position
    assert report["bodies"] == 2
    p = prepared("beetle")
    assert any("united" in r for r in p.repairs)


@pytest.mark.parametrize("name", REPAIRED)
def test_repair_keeps_the_visible_surface(name: str) -> None:
    """Non-generated output area: at least the input area minus what lies inside other parts
    (bounded here by 15 %), and never more than the input."""
    r = raw(name)
    p = prepared(name)
    s = p.surface
    before = _area(r.positions, r.triangles)
    kept = _area(s.positions, s.triangles[~s.generated])
    assert kept <= before * (1 + 1e-9)
    assert kept >= 0.85 * before


@pytest.mark.parametrize("name", PREPARED)
def test_prepared_surface_is_a_closed_manifold_manifold3d_accepts(name: str) -> None:
    s = prepared(name).surface
    assert manifold_status(s.positions, s.triangles) == "NoError"
    table = topo.edge_table(s.triangles)
    assert (table.counts == 2).all()
    _, conflicts = topo.orientation_flips(s.triangles, table)
    assert conflicts == 0 and not topo.orientation_flips(s.triangles, table)[0].any()
    assert prepared(name).volume > 0
    assert s.triangles.dtype == np.int32 and s.positions.dtype == np.float64
    n = len(s.triangles)
    assert s.corner_normals.shape == (n, 3, 3) and s.materials.shape == (n,)
    assert np.allclose(np.linalg.norm(s.corner_normals, axis=2), 1, atol=1e-3)
    assert s.generated.shape == (n,) and s.generated.dtype == np.bool_
    assert not s.positions.flags.writeable


@pytest.mark.parametrize("name", REPAIRED)
def test_generated_caps_face_outward_and_carry_a_valid_material(name: str) -> None:
    s = prepared(name).surface
    gen = s.generated
    assert gen.any()
    p = s.positions[s.triangles[gen]]
    face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    facing = np.einsum("ij,ij->i", face, s.corner_normals[gen].mean(axis=1))
    assert np.all(facing > 0)
    assert np.all((s.materials >= 0) & (s.materials < len(s.material_names)))


@pytest.mark.parametrize("name", FLAT)
def test_flat_meshes_are_refused_naming_the_reason(name: str) -> None:
    report = diagnose(raw(name))
    assert not report["preparable"] and "flat" in report["refusal"]
    assert report["actions"]["mesh"].startswith("refused: the mesh encloses no volume")
    with pytest.raises(MeshError, match="encloses no volume: it is flat"):
        prepare_mesh(mesh_bytes(name), f"{name}.obj", CHEAP)


@pytest.mark.slow  # prepares twelve meshes
def test_ten_prepare_and_two_are_refused() -> None:
    outcomes = {n: diagnose(raw(n))["preparable"] for n in PREPARED + FLAT}
    assert sum(outcomes.values()) == 10
    assert [n for n, ok in outcomes.items() if not ok] == FLAT


def _obj(positions: np.ndarray, triangles: np.ndarray) -> bytes:
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in positions.tolist()]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in triangles.tolist()]
    return ("\n".join(lines) + "\n").encode()


def test_inside_out_and_inconsistently_wound_meshes_are_turned_outward() -> None:
    r = raw("cow")
    reference = prepared("cow").volume
    inside_out = prepare_mesh(_obj(r.positions, r.triangles[:, ::-1]), "cow.obj", CHEAP)
    assert any("inside-out" in x for x in inside_out.repairs)
    assert inside_out.volume == pytest.approx(reference, rel=1e-12)
    mixed = r.triangles.copy()
    mixed[::3] = mixed[::3, ::-1]
    rewound = prepare_mesh(_obj(r.positions, mixed), "cow.obj", CHEAP)
    assert any("re-wound" in x for x in rewound.repairs)
    assert rewound.volume == pytest.approx(reference, rel=1e-12)
    s = rewound.surface
    assert manifold_status(s.positions, s.triangles) == "NoError"
