"""GLB output: Khronos glTF-Validator clean, loads in trimesh with one node per fragment."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import trimesh

import cleave_patterns
from cleave.engine import fracture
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
        centre(pm),
        (0, 0, 1),
        None,
        covering_scale(pm) / 2,
        4,
    )
    data = r.to_glb()
    path = tmp_path / "result.glb"
    path.write_bytes(data)
    report = gltf_validate(path)
    issues = report["issues"]  # type: ignore[index]
    assert issues["numErrors"] == 0, issues["messages"][:5]

    doc = _json_chunk(data)
    assert len(doc["nodes"]) == len(r.fragments)  # type: ignore[arg-type]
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
        assert np.isclose(meta["mass"], f.mass)
        assert np.allclose(meta["center_of_mass"], f.center_of_mass)
        assert np.allclose(np.asarray(meta["inertia"]), f.inertia)
        assert meta["hulls"] and len(meta["hulls"][0]["vertices"]) <= 64
        assert "linear_velocity" in meta and "bonds" in meta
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
        centre(pm),
        None,
        0.3 * covering_scale(pm),
        covering_scale(pm) / 2,
        0,
    )
    rem = next(f for f in r.fragments if f.remainder)
    path = tmp_path / "one.glb"
    path.write_bytes(rem.to_glb())
    assert gltf_validate(path)["issues"]["numErrors"] == 0  # type: ignore[index]
    meta = rem.metadata()
    assert meta["remainder"] is True and meta["cell"] == -1
    json.dumps(meta, allow_nan=False)
