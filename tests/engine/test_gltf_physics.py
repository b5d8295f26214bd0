"""Standard glTF physics in the GLB: OMI_physics_body / OMI_physics_shape carry each
fragment's rigid body and compound convex shapes."""

from __future__ import annotations

import itertools
import json
import struct
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import trimesh

import cleave_patterns
from cleave.engine import FractureOptions, FractureRequest, fracture
from cleave.engine.model import SCHEMA_VERSION, FractureResult
from cleave.engine.output.glb import GlbNode, write_glb
from cleave.engine.output.gltf_physics import BodyPhysics, principal_inertia
from cleave.prep import prepare_mesh
from cleave.prep.model import ConvexPiece, PreparedMesh, SurfaceMesh

OMI_BODY, OMI_SHAPE = "OMI_physics_body", "OMI_physics_shape"


def _rotation(q: list[float]) -> np.ndarray:
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _tensor(diag: list[float], q: list[float]) -> np.ndarray:
    r = _rotation(q)
    return np.asarray(r @ np.diag(diag) @ r.T)


def test_principal_inertia_reconstructs_the_tensor_with_fixed_conventions() -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        a = rng.normal(size=(3, 3))
        t = a @ a.T + 1e-3 * np.eye(3)
        got = principal_inertia(t)
        assert got is not None
        diag, q = got
        assert np.isclose(np.linalg.norm(q), 1.0, atol=1e-12) and q[3] >= 0
        assert diag == sorted(diag) and min(diag) > 0
        np.testing.assert_allclose(_tensor(diag, q), t, atol=1e-12 * np.abs(t).max())
        r = _rotation(q)
        assert np.isclose(np.linalg.det(r), 1.0)
        for c in range(2):  # sign convention: largest-magnitude component positive
            assert r[int(np.argmax(np.abs(r[:, c]))), c] > 0
        assert principal_inertia(t.copy()) == got  # deterministic


def test_an_axis_aligned_tensor_keeps_its_axes_and_degenerate_ones_give_none() -> None:
    assert principal_inertia(np.diag([3.0, 1.0, 2.0])) == ([3.0, 1.0, 2.0], [0.0, 0.0, 0.0, 1.0])
    assert principal_inertia(np.zeros((3, 3))) is None
    assert principal_inertia(np.full((3, 3), np.nan)) is None
    sliver = principal_inertia(np.diag([1.0, 1.0, 0.0]))  # a flat body's zero moment
    assert sliver is not None and sliver[0][2] > 0  # a zero reads as "compute it"


def _chunks(data: bytes) -> tuple[dict[str, Any], bytes]:
    size = struct.unpack_from("<I", data, 12)[0]
    doc: dict[str, Any] = json.loads(data[20 : 20 + size])
    return doc, data[20 + size + 8 :]


def _accessor(doc: dict[str, Any], binary: bytes, index: int) -> np.ndarray:
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    dtype = {5126: np.float32, 5125: np.uint32}[acc["componentType"]]
    width = {"SCALAR": 1, "VEC3": 3}[acc["type"]]
    at = view["byteOffset"] + acc.get("byteOffset", 0)
    out = np.frombuffer(binary, dtype, acc["count"] * width, at)
    return out.reshape(-1, width) if width > 1 else out


def _shape_mesh(doc: dict[str, Any], binary: bytes, mesh: int) -> tuple[np.ndarray, np.ndarray]:
    (prim,) = doc["meshes"][mesh]["primitives"]
    assert prim["mode"] == 4 and set(prim["attributes"]) == {"POSITION"}
    acc = doc["accessors"][prim["attributes"]["POSITION"]]
    pos = _accessor(doc, binary, prim["attributes"]["POSITION"])
    assert acc["min"] == pos.min(axis=0).tolist() and acc["max"] == pos.max(axis=0).tolist()
    return pos, _accessor(doc, binary, prim["indices"]).reshape(-1, 3)


@cache
def _box() -> PreparedMesh:
    mesh = trimesh.creation.box((1.0, 0.6, 0.4))
    return prepare_mesh(mesh.export(file_type="obj").encode(), "box.obj")


@cache
def _box_result() -> FractureResult:
    """A box fractured with the default (non-zero) velocities."""
    return fracture(_box(), cleave_patterns.build("uniform-64"), FractureRequest([0.1, 0.05, 0.0]))


def _scene_nodes(doc: dict[str, Any]) -> set[int]:
    seen: set[int] = set()
    todo = list(doc["scenes"][doc["scene"]]["nodes"])
    while todo:
        n = todo.pop()
        seen.add(n)
        todo += doc["nodes"][n].get("children", [])
    return seen


def _check_body(doc: dict[str, Any], binary: bytes, index: int, body: BodyPhysics) -> None:
    """Node ``index`` is ``body`` as an OMI rigid body with its shapes as children."""
    node = doc["nodes"][index]
    motion = node["extensions"][OMI_BODY]["motion"]
    assert motion["type"] == "dynamic" and motion["centerOfMass"] == [0.0, 0.0, 0.0]
    assert motion["mass"] == body.mass
    assert motion["linearVelocity"] == body.linear_velocity.tolist()
    assert motion["angularVelocity"] == body.angular_velocity.tolist()
    tensor = _tensor(motion["inertiaDiagonal"], motion["inertiaOrientation"])
    np.testing.assert_allclose(tensor, body.inertia, atol=1e-10 * np.abs(body.inertia).max())
    children = node.get("children", [])
    assert len(children) == len(body.shapes)
    shapes = doc.get("extensions", {}).get(OMI_SHAPE, {}).get("shapes", [])
    origin = np.asarray(node["translation"])
    for child, piece in zip(children, body.shapes, strict=True):
        collider = doc["nodes"][child]
        assert not {"mesh", "translation", "rotation", "scale", "matrix"} & set(collider)
        shape = shapes[collider["extensions"][OMI_BODY]["collider"]["shape"]]
        assert shape["type"] == "convex"
        pos, tri = _shape_mesh(doc, binary, shape["convex"]["mesh"])
        np.testing.assert_allclose(pos + origin, piece.vertices, atol=1e-6)  # float32
        assert np.array_equal(tri, piece.triangles)


def test_every_fragment_node_is_an_omi_rigid_body_with_its_shapes() -> None:
    r = _box_result()
    data = r.to_glb()
    assert data == r.to_glb()  # byte-deterministic
    doc, binary = _chunks(data)
    assert doc["scenes"][0]["nodes"] == list(range(len(r.fragments)))
    assert {OMI_BODY, OMI_SHAPE} <= set(doc["extensionsUsed"])
    assert "extensionsRequired" not in doc  # optional: plain viewers ignore them
    # every node is in the scene (importers that take orphan nodes as roots show nothing
    # extra), and only fragment nodes have a mesh: the collision meshes are never drawn
    assert _scene_nodes(doc) == set(range(len(doc["nodes"])))
    rendered = {n["mesh"] for n in doc["nodes"] if "mesh" in n}
    assert len(rendered) == len(r.fragments)
    shape_meshes = {s["convex"]["mesh"] for s in doc["extensions"][OMI_SHAPE]["shapes"]}
    assert not rendered & shape_meshes  # collision meshes are never drawn
    for i, f in enumerate(r.fragments):
        node = doc["nodes"][i]
        assert node["name"] == f.id
        assert node["translation"] == f.center_of_mass.tolist()
        assert node["extras"] == f.extras()
        assert node["extras"]["schema"] == SCHEMA_VERSION == 2
        assert not {"hulls", "inertia", "center_of_mass", "linear_velocity"} & set(node["extras"])
        _check_body(doc, binary, i, f.body())


def _box_mesh(lo: np.ndarray, hi: np.ndarray) -> SurfaceMesh:
    b = trimesh.creation.box(bounds=np.stack([lo, hi]))
    n = len(b.faces)
    normals = np.repeat(b.face_normals[:, None, :], 3, axis=1).astype(np.float32)
    return SurfaceMesh(
        np.asarray(b.vertices, dtype=np.float64),
        np.asarray(b.faces, dtype=np.int32),
        np.zeros((n, 3, 2), dtype=np.float32),
        normals,
        np.zeros(n, dtype=np.int32),
        np.zeros(n, dtype=bool),
        ("default",),
    )


def _slab(lo: np.ndarray, hi: np.ndarray) -> ConvexPiece:
    b = trimesh.creation.box(bounds=np.stack([lo, hi]))
    return ConvexPiece(np.asarray(b.vertices, dtype=np.float64), np.asarray(b.faces, np.int32))


@pytest.mark.parametrize("count", [0, 1, 3])
def test_any_number_of_shapes_per_body(count: int, tmp_path: Path, gltf_validate) -> None:  # type: ignore[no-untyped-def]
    lo, hi = np.array([0.0, 0.0, 0.0]), np.array([3.0, 1.0, 2.0])
    cuts = np.linspace(0.0, 3.0, count + 1)
    shapes = tuple(
        _slab(np.array([a, 0, 0]), np.array([b, 1, 2])) for a, b in itertools.pairwise(cuts)
    )
    com = (lo + hi) / 2
    inertia = 6.0 / 12 * np.diag([1 + 4, 9 + 4, 9 + 1.0])
    body = BodyPhysics(6.0, inertia, np.array([0.0, 1.0, 0.0]), np.array([0.5, 0, 0]), shapes)
    nodes = [
        GlbNode("a", com, _box_mesh(lo, hi), {"k": 1}, body),
        GlbNode("b", com + 5, _box_mesh(lo + 5, hi + 5), {}, None),  # no rigid body
    ]
    data = write_glb(nodes, ("default",), 0, {})
    doc, binary = _chunks(data)
    _check_body(doc, binary, 0, body)
    assert "extensions" not in doc["nodes"][1] and "children" not in doc["nodes"][1]
    assert doc["scenes"][0]["nodes"] == [0, 1] and len(doc["nodes"]) == 2 + count
    assert _scene_nodes(doc) == set(range(len(doc["nodes"])))
    assert (OMI_SHAPE in doc["extensionsUsed"]) == (count > 0)
    assert (OMI_SHAPE in doc.get("extensions", {})) == (count > 0)  # shapes: minItems 1
    path = tmp_path / "n.glb"
    path.write_bytes(data)
    issues = gltf_validate(path)["issues"]
    assert issues["numErrors"] == 0 and issues["numWarnings"] == 0, issues["messages"]
    codes = {m["code"] for m in issues["messages"]}
    assert codes <= {"UNSUPPORTED_EXTENSION", "UNUSED_OBJECT"}  # infos only


def test_the_validator_reports_only_infos_on_a_fracture(tmp_path: Path, gltf_validate) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "box.glb"
    path.write_bytes(_box_result().to_glb())
    issues = gltf_validate(path)["issues"]
    assert issues["numErrors"] == 0 and issues["numWarnings"] == 0, issues["messages"][:5]
    unsupported = {m["pointer"] for m in issues["messages"] if m["code"] == "UNSUPPORTED_EXTENSION"}
    assert len(unsupported) == 2  # the two physics extensions, reported as infos


def test_frag_metadata_exposes_the_shapes_and_principal_inertia() -> None:
    r = fracture(
        _box(),
        cleave_patterns.build("uniform-64"),
        FractureRequest([0.1, 0.05, 0.0], options=FractureOptions(speed=0.0)),
    )
    for f in r.fragments:
        meta = f.metadata()
        json.dumps(meta, allow_nan=False)
        assert meta["schema"] == SCHEMA_VERSION and {**meta, **f.extras()} == meta
        assert len(meta["hulls"]) == len(f.hulls)
        for h, piece in zip(meta["hulls"], f.hulls, strict=True):
            np.testing.assert_allclose(np.add(h["vertices"], f.center_of_mass), piece.vertices)
            assert h["triangles"] == piece.triangles.tolist()
        tensor = _tensor(meta["inertia_diagonal"], meta["inertia_orientation"])
        np.testing.assert_allclose(tensor, f.inertia, atol=1e-10 * np.abs(f.inertia).max())
        assert meta["linear_velocity"] == [0.0, 0.0, 0.0]
