"""Import: every format gives the same welded topology; submeshes keep their materials."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from cleave.prep import load_mesh, prepare_mesh
from cleave.prep.load import detect_format
from tests.prep.conftest import CHEAP, mesh_bytes, raw


def _spot_trimesh() -> trimesh.Trimesh:
    mesh = trimesh.load(
        trimesh.util.wrap_as_stream(mesh_bytes("spot")), file_type="obj", process=False
    )
    assert isinstance(mesh, trimesh.Trimesh)
    return mesh


@pytest.mark.parametrize("fmt", ["glb", "stl", "ply", "obj"])
def test_every_format_gives_the_same_closed_volume(fmt: str) -> None:
    data = _spot_trimesh().export(file_type=fmt)
    data = data if isinstance(data, bytes) else data.encode()
    mesh = load_mesh(data, f"spot.{fmt}")
    reference = raw("spot")
    assert mesh.format == fmt
    assert len(mesh.triangles) == len(reference.triangles)
    assert len(mesh.positions) == len(reference.positions)  # welded: seams and STL soup merged
    p = prepare_mesh(data, f"spot.{fmt}", CHEAP)
    assert p.repairs == ()
    assert p.volume == pytest.approx(0.718258788, rel=1e-6)


def test_glb_keeps_uvs_and_normals() -> None:
    source = _spot_trimesh()
    data = source.export(file_type="glb")
    mesh = load_mesh(data, "model/gltf-binary")
    assert mesh.corner_uvs is not None
    expected = np.asarray(source.visual.uv)[np.asarray(source.faces)]
    # glTF flips v (v' = 1 - v) on export and trimesh flips it back on import
    np.testing.assert_allclose(mesh.corner_uvs, expected, atol=1e-6)
    assert np.allclose(np.linalg.norm(mesh.corner_normals, axis=2), 1, atol=1e-4)


def test_submeshes_become_one_object_with_a_material_per_triangle() -> None:
    a = trimesh.creation.box(extents=(1, 1, 1))
    b = trimesh.creation.icosphere(subdivisions=1, radius=0.4)
    b.apply_translation((3, 0, 0))
    a.visual = trimesh.visual.TextureVisuals(
        material=trimesh.visual.material.PBRMaterial(name="wood")
    )
    b.visual = trimesh.visual.TextureVisuals(
        material=trimesh.visual.material.PBRMaterial(name="metal")
    )
    scene = trimesh.Scene()
    scene.add_geometry(a, node_name="a", geom_name="a")
    scene.add_geometry(
        b,
        node_name="b",
        geom_name="b",
        transform=trimesh.transformations.translation_matrix((0, 1, 0)),
    )
    data = scene.export(file_type="glb")
    mesh = load_mesh(data, "scene.glb")
    assert sorted(mesh.material_names) == ["metal", "wood"]
    counts = {
        mesh.material_names[m]: int(c)
        for m, c in zip(*np.unique(mesh.materials, return_counts=True), strict=True)
    }
    assert counts == {"wood": 12, "metal": 80}
    # the node transform is applied: the sphere's centre moved to (3, 1, 0)
    metal = mesh.material_names.index("metal")
    centre = mesh.positions[np.unique(mesh.triangles[mesh.materials == metal])].mean(axis=0)
    np.testing.assert_allclose(centre, (3, 1, 0), atol=1e-6)
    p = prepare_mesh(data, "scene.glb", CHEAP)
    assert p.volume == pytest.approx(1 + float(b.volume), rel=1e-6)  # GLB stores float32
    assert p.repairs == ()


def test_format_detection_by_name_media_type_and_content() -> None:
    assert detect_format(b"", "thing.OBJ") == "obj"
    assert detect_format(b"", "model/gltf-binary") == "glb"
    assert detect_format(b"glTF\x02\0\0\0", None) == "glb"
    assert detect_format(b"ply\nformat ascii 1.0\n", None) == "ply"
    assert detect_format(b"solid x\n facet normal 0 0 1\n", None) == "stl"
    assert detect_format(b"# comment\nv 0 0 0\n", "application/octet-stream") == "obj"
    assert detect_format(b"# a long header\n" * 2000 + b"v 0 0 0\n", None) == "obj"


def test_prepare_reports_progress_up_to_one() -> None:
    seen: list[float] = []
    prepare_mesh(mesh_bytes("suzanne"), "suzanne.obj", CHEAP, seen.append)
    assert seen[-1] == 1.0 and seen == sorted(seen) and len(seen) >= 4
