"""Uniting overlapping bodies keeps the visible surface's attributes, interpolated exactly."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from cleave.prep import prepare_mesh
from cleave.prep.union import manifold_status
from tests.prep.conftest import CHEAP


def _uv(p: np.ndarray) -> np.ndarray:
    """A UV field linear in position: interpolating it anywhere on a face is exact."""
    return np.stack([p[..., 0] + 2 * p[..., 1] + 3 * p[..., 2], p[..., 0] - p[..., 1]], axis=-1)


def _obj_of_two_overlapping_boxes() -> bytes:
    lines = []
    offset = 0
    for centre, name in (((0, 0, 0), "red"), ((0.5, 0.4, 0.3), "blue")):
        box = trimesh.creation.box(extents=(1, 1, 1))
        box.apply_translation(centre)
        lines.append(f"usemtl {name}")
        for v in box.vertices:
            lines.append("v {:.6f} {:.6f} {:.6f}".format(*v))
        for v in box.vertices:
            lines.append("vt {:.6f} {:.6f}".format(*_uv(v)))
        for f in box.faces + 1 + offset:
            lines.append("f " + " ".join(f"{i}/{i}" for i in f))
        offset += len(box.vertices)
    return ("\n".join(lines) + "\n").encode()


def test_union_interpolates_uvs_on_new_vertices_and_keeps_materials() -> None:
    p = prepare_mesh(_obj_of_two_overlapping_boxes(), "boxes.obj", CHEAP)
    s = p.surface
    assert any("united 2 overlapping parts" in r for r in p.repairs)
    assert manifold_status(s.positions, s.triangles) == "NoError"
    # union volume: two unit cubes overlapping in a 0.5 x 0.6 x 0.7 box
    assert p.volume == pytest.approx(2 - 0.5 * 0.6 * 0.7, rel=1e-9)
    assert not s.generated.any()
    assert s.corner_uvs is not None
    corners = s.positions[s.triangles]
    np.testing.assert_allclose(s.corner_uvs, _uv(corners), atol=1e-5)
    # the first box's faces are "red", the second's "blue"; both survive
    assert sorted(s.material_names) == ["blue", "red"]
    centres = corners.mean(axis=1)
    red = s.material_names.index("red")
    inside_red_box = np.all(np.abs(centres) <= 0.5 + 1e-9, axis=1)
    assert np.all(inside_red_box[s.materials == red])
    # normals stay outward and unit
    face = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    assert np.all(np.einsum("ij,ij->i", face, s.corner_normals.mean(axis=1)) > 0)
