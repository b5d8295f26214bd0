"""GLB output: Khronos glTF-Validator clean, loads in trimesh with one node per fragment."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest
import trimesh

import cleave_patterns
from cleave.engine import FractureRequest, fracture
from cleave.engine.output.glb import render_arrays
from cleave.prep.model import SurfaceMesh
from tests.engine.conftest import centre, covering_scale, prepared


def _json_chunk(data: bytes) -> dict[str, object]:
    magic, version, length = struct.unpack("<III", data[:12])
    assert (magic, version, length) == (0x46546C67, 2, len(data))
    size, kind = struct.unpack("<II", data[12:20])
    assert kind == 0x4E4F534A
    doc: dict[str, object] = json.loads(data[20 : 20 + size])
    return doc


def test_glb_is_valid_and_loads_with_physics_extras(tmp_path: Path, gltf_validate) -> None:  # type: ignore[no-untyped-def]
    pm = prepared("spot.obj")
    r = fracture(
        pm,
        cleave_patterns.build("impact-200"),
        FractureRequest(centre(pm), (0, 0, 1), None, covering_scale(pm) / 2, 4),
    )
    data = r.to_glb()
    path = tmp_path / "result.glb"
    path.write_bytes(data)
    report = gltf_validate(path)
    issues = report["issues"]  # type: ignore[index]
    assert issues["numErrors"] == 0, issues["messages"][:5]

    doc = _json_chunk(data)
    # the scene is the fragment nodes (their collider children and the KHR shape-data
    # nodes follow them; tests/engine/test_gltf_physics.py checks those)
    assert doc["scenes"][0]["nodes"] == list(range(len(r.fragments)))  # type: ignore[index]
    scene = trimesh.load(str(path))
    roots = [n for n in scene.graph.transforms.successors("world") if n != "world"]
    children = list(scene.graph.transforms.children.get("world", []))
    assert sorted(children) == sorted(f.id for f in r.fragments)
    assert len(roots) >= len(r.fragments)
    by_id = {f.id: f for f in r.fragments}
    for name in children:
        meta = scene.graph.transforms.edge_data[("world", name)]["metadata"]
        f = by_id[name]
        assert meta["id"] == f.id and meta["cell"] == f.cell
        assert np.isclose(meta["mass"], f.mass) and "bonds" in meta
        assert {k: meta[k] for k in f.extras()} == f.extras()  # the summary
        assert "hulls" not in meta and "inertia" not in meta  # physics: the extensions
    # the signed volume of all loaded triangles (world space) is the mesh volume
    total = 0.0
    for g in scene.dump():
        c = np.asarray(g.vertices)[np.asarray(g.faces)]
        total += float(np.einsum("ij,ij->i", c[:, 0], np.cross(c[:, 1], c[:, 2])).sum()) / 6
    assert abs(total - pm.volume) <= 1e-4 * pm.volume  # float32 positions


def test_single_fragment_glb_is_valid(tmp_path: Path, gltf_validate) -> None:  # type: ignore[no-untyped-def]
    pm = prepared("cow.obj")
    r = fracture(
        pm,
        cleave_patterns.build("uniform-64"),
        FractureRequest(centre(pm), None, 0.3 * covering_scale(pm), covering_scale(pm) / 2, 0),
    )
    rem = next(f for f in r.fragments if f.remainder)
    path = tmp_path / "one.glb"
    path.write_bytes(rem.to_glb())
    assert gltf_validate(path)["issues"]["numErrors"] == 0  # type: ignore[index]
    meta = rem.metadata()
    assert meta["remainder"] is True and meta["cell"] == -1
    json.dumps(meta, allow_nan=False)


def _reference_render(mesh: SurfaceMesh) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Render vertices the slow, obvious way: fixed unit normals, corners deduplicated by
    (position index, normal bits, UV bits) in order of first appearance, indices grouped
    by material."""
    n = mesh.triangle_count
    nrm = np.asarray(mesh.corner_normals, dtype=np.float32).reshape(n, 3, 3).copy()
    pos = mesh.positions
    for t in range(n):
        a, b, c = pos[mesh.triangles[t]]
        flat = np.cross(b - a, c - a)
        for k in range(3):
            x = nrm[t, k]
            len2 = np.float32(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
            if not len2 > np.float32(1e-12):
                ln = max(float(np.sqrt(flat @ flat)), 1e-300)
                x = (flat / ln).astype(np.float32)
                len2 = np.float32(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
                if not len2 > np.float32(1e-12):
                    x = np.array([0, 0, 1], dtype=np.float32)
                    len2 = np.float32(1.0)
            if abs(len2 - np.float32(1.0)) > np.float32(1e-6):
                x = (x.astype(np.float64) / np.linalg.norm(x.astype(np.float64))).astype(np.float32)
            nrm[t, k] = x
    uv = np.asarray(mesh.corner_uvs, dtype=np.float32).reshape(n, 3, 2)
    seen: dict[tuple[int, bytes], int] = {}
    first: list[int] = []
    idx = np.empty((n, 3), dtype=np.uint32)
    for t in range(n):
        for k in range(3):
            key = (int(mesh.triangles[t, k]), nrm[t, k].tobytes() + uv[t, k].tobytes())
            if key not in seen:
                seen[key] = len(first)
                first.append(3 * t + k)
            idx[t, k] = seen[key]
    f = np.asarray(first)
    vpos = pos[mesh.triangles.reshape(-1)[f]].astype(np.float32)
    grouped = idx[np.argsort(mesh.materials, kind="stable")]
    return vpos, nrm.reshape(-1, 3)[f], uv.reshape(-1, 2)[f], grouped


def test_render_vertices_match_a_reference_with_seams_bad_normals_and_materials() -> None:
    rng = np.random.default_rng(5)
    pos = rng.normal(size=(30, 3))
    tri = np.array([rng.choice(30, 3, replace=False) for _ in range(200)], dtype=np.int32)
    tri[7] = [3, 3, 4]  # degenerate: its zero normals fall back to (0, 0, 1)
    nrm = rng.normal(size=(200, 3, 3)).astype(np.float32)
    nrm /= np.linalg.norm(nrm, axis=2, keepdims=True)
    nrm[::3] = nrm[0]  # many equal attributes, so corners get shared
    uv = rng.integers(0, 3, size=(200, 3, 2)).astype(np.float32)
    nrm[5, 1] = 0.0  # zero normal: the flat triangle normal
    nrm[6, 2] *= 3.0  # not unit: renormalised
    nrm[7] = 0.0
    nrm[8, 0] = np.nan  # non-finite: the flat normal
    mats = rng.integers(0, 3, size=200).astype(np.int32)
    mesh = SurfaceMesh(pos, tri, uv, nrm, mats, np.zeros(200, dtype=bool), ("a", "b", "c"))
    got = render_arrays(mesh, np.zeros(3))
    want = _reference_render(mesh)
    assert len(got[0]) < 600  # some corners were shared
    for g, w in zip(got, want, strict=True):
        assert g.dtype == w.dtype and np.array_equal(g.view(np.uint8), w.view(np.uint8))
    row = int(np.flatnonzero(np.argsort(mats, kind="stable") == 7)[0])
    assert np.array_equal(got[1][got[3][row]], np.tile(np.float32([0, 0, 1]), (3, 1)))


@pytest.mark.parametrize("bad", [-1, 3])
def test_a_material_outside_the_names_is_refused(bad: int) -> None:
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=np.float64)
    tri = np.array([[0, 1, 2], [0, 2, 1]], dtype=np.int32)
    nrm = np.tile(np.float32([0, 0, 1]), (2, 3, 1))
    uv = np.zeros((2, 3, 2), dtype=np.float32)
    mats = np.array([0, bad], dtype=np.int32)
    mesh = SurfaceMesh(pos, tri, uv, nrm, mats, np.zeros(2, dtype=bool), ("a", "b", "c"))
    with pytest.raises(ValueError, match="material"):
        render_arrays(mesh, np.zeros(3))
