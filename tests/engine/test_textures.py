"""Textured fragments: exterior primitives keep the source material (textures, samplers,
images embedded byte for byte), cut faces get the interior material (configurable per
mesh and per request), normal maps get tangents that match the source, output is valid
glTF and byte-deterministic."""

from __future__ import annotations

import base64
import hashlib
import shutil
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import cleave_patterns
from cleave.engine import FractureOptions, FractureRequest, fracture
from cleave.engine.source.loading import load_prepared
from cleave.errors import FractureError
from cleave.prep import DecomposeParams, PrepareParams, prepare_mesh
from cleave.prep.materials import INTERIOR_NAME
from cleave.prep.model import PreparedMesh
from tests.conftest import mesh_path
from tests.prep.test_materials import BASE, EMIT, MR, NORMAL, OCC, full_glb
from tests.prep.textured import FACES, accessor_array, box_obj, png, read_glb, view_bytes

CHEAP = PrepareParams(decomposition=DecomposeParams(max_pieces=8))
GREY, BROWN = [0.8, 0.8, 0.8, 1.0], [0.55, 0.35, 0.25, 1.0]


@cache
def textured_box() -> PreparedMesh:
    return prepare_mesh(full_glb(), "box.glb", CHEAP)


def _fracture(pm: PreparedMesh, options: FractureOptions | None = None, cells: int = 8) -> Any:
    lo, hi = pm.bounds
    centre = [float(x) for x in 0.5 * (lo + hi)]
    scale = float(0.75 * np.linalg.norm(hi - lo))
    pattern = _pattern(cells)
    return fracture(
        pm,
        pattern,
        FractureRequest(centre, (0, 0, 1), None, scale, 0, options or FractureOptions()),
    )


@cache
def _pattern(cells: int) -> cleave_patterns.Pattern:
    return cleave_patterns.generate(cleave_patterns.PatternSpec.create("uniform", cells, 1))


def _render_primitives(doc: dict[str, Any]) -> list[dict[str, Any]]:
    """The primitives of the fragment nodes' render meshes (not collision shapes)."""
    roots = doc["scenes"][0]["nodes"]
    return [p for n in roots for p in doc["meshes"][doc["nodes"][n]["mesh"]]["primitives"]]


def _images(doc: dict[str, Any], chunk: bytes) -> list[bytes]:
    out = []
    for img in doc.get("images", []):
        assert set(img) == {"bufferView", "mimeType"}
        assert "target" not in doc["bufferViews"][img["bufferView"]]
        out.append(view_bytes(doc, chunk, img["bufferView"]))
    return out


def _texture_image(doc: dict[str, Any], chunk: bytes, info: dict[str, Any]) -> bytes:
    tex = doc["textures"][info["index"]]
    return view_bytes(doc, chunk, doc["images"][tex["source"]]["bufferView"])


def _check_primitives(doc: dict[str, Any], exterior: set[str]) -> tuple[int, int]:
    """Every primitive uses a source material for exterior faces and the interior one
    for cut faces (checked against the fragments' own material indices by the caller)."""
    names = [m["name"] for m in doc["materials"]]
    ext = cut = 0
    for prim in _render_primitives(doc):
        name = names[prim["material"]]
        if name in exterior:
            ext += 1
        else:
            assert name == INTERIOR_NAME
            cut += 1
    return ext, cut


def test_textured_glb_fragments_keep_materials_textures_and_images(  # type: ignore[no-untyped-def]
    tmp_path: Path, gltf_validate
) -> None:
    pm = textured_box()
    r = _fracture(pm)
    data = r.to_glb()
    assert r.to_glb() == data == _fracture(textured_box()).to_glb()  # deterministic
    doc, chunk = read_glb(data)
    assert _images(doc, chunk) == [BASE, MR, NORMAL, OCC, EMIT]  # each once, unchanged
    assert [i["mimeType"] for i in doc["images"]] == ["image/png"] * 3 + ["image/jpeg", "image/png"]
    by_name = {m["name"]: m for m in doc["materials"]}
    painted = by_name["painted"]
    pbr = painted["pbrMetallicRoughness"]
    assert pbr["baseColorFactor"] == [0.9, 0.8, 0.7, 0.6]
    assert (pbr["metallicFactor"], pbr["roughnessFactor"]) == (0.25, 0.75)
    assert _texture_image(doc, chunk, pbr["baseColorTexture"]) == BASE
    assert _texture_image(doc, chunk, pbr["metallicRoughnessTexture"]) == MR
    assert _texture_image(doc, chunk, painted["normalTexture"]) == NORMAL
    assert painted["normalTexture"]["scale"] == 0.8
    assert _texture_image(doc, chunk, painted["occlusionTexture"]) == OCC
    assert painted["occlusionTexture"]["strength"] == 0.7
    assert _texture_image(doc, chunk, painted["emissiveTexture"]) == EMIT
    assert painted["emissiveFactor"] == [0.1, 0.2, 0.3]
    assert (painted["alphaMode"], painted["alphaCutoff"], painted["doubleSided"]) == (
        "MASK",
        0.4,
        True,
    )
    sampler = doc["samplers"][doc["textures"][pbr["baseColorTexture"]["index"]]["sampler"]]
    assert sampler == {"magFilter": 9729, "minFilter": 9987, "wrapS": 33071, "wrapT": 33648}
    assert by_name["plain"]["pbrMetallicRoughness"]["baseColorFactor"] == [0.1, 0.2, 0.3, 1.0]
    assert by_name[INTERIOR_NAME]["pbrMetallicRoughness"]["baseColorFactor"] == BROWN
    ext, cut = _check_primitives(doc, {"painted", "plain"})
    assert ext >= len(r.fragments) and cut >= len(r.fragments)  # every fragment was cut
    for f in r.fragments:  # the fragments' own triangles: cut faces are interior
        names = f.mesh.material_names
        gen = np.asarray(f.mesh.generated)
        assert {names[m] for m in np.asarray(f.mesh.materials)[gen]} == {INTERIOR_NAME}
        assert {names[m] for m in np.asarray(f.mesh.materials)[~gen]} <= {"painted", "plain"}
    path = tmp_path / "box.glb"
    path.write_bytes(data)
    report = gltf_validate(path)
    assert report["issues"]["numErrors"] == 0, report["issues"]["messages"][:5]
    one = tmp_path / "one.glb"
    one.write_bytes(r.fragments[0].to_glb())
    assert gltf_validate(one)["issues"]["numErrors"] == 0
    assert _images(*read_glb(r.fragments[0].to_glb())) == [BASE, MR, NORMAL, OCC, EMIT]


def test_uvs_are_written_in_gltf_convention() -> None:
    r = _fracture(textured_box())
    f = r.fragments[0]
    doc, chunk = read_glb(f.to_glb())
    attrs = _render_primitives(doc)[0]["attributes"]
    uv = accessor_array(doc, chunk, attrs["TEXCOORD_0"])
    pos = accessor_array(doc, chunk, attrs["POSITION"]) + f.center_of_mass
    corners = np.asarray(f.mesh.positions)[np.asarray(f.mesh.triangles)].reshape(-1, 3)
    cuv = np.asarray(f.mesh.corner_uvs).reshape(-1, 2)
    for p, (u, v) in zip(pos, uv, strict=True):
        here = np.linalg.norm(corners - p, axis=1) < 1e-5
        assert here.any()
        assert np.any(np.all(np.abs(cuv[here] - (u, 1 - v)) < 1e-6, axis=1))  # v flipped


def test_normal_mapped_primitives_get_tangents_along_the_source_uv_direction() -> None:
    r = _fracture(textured_box(), cells=16)
    checked = 0
    for f in r.fragments:
        doc, chunk = read_glb(f.to_glb())
        names = [m["name"] for m in doc["materials"]]
        for prim in _render_primitives(doc):
            attrs = prim["attributes"]
            if names[prim["material"]] != "painted":
                assert "TANGENT" not in attrs  # no normal map: no tangents
                continue
            tan = accessor_array(doc, chunk, attrs["TANGENT"]).astype(np.float64)
            nrm = accessor_array(doc, chunk, attrs["NORMAL"]).astype(np.float64)
            idx = np.unique(accessor_array(doc, chunk, prim["indices"]))
            t, w, n = tan[idx, :3], tan[idx, 3], nrm[idx]
            assert np.allclose(np.linalg.norm(t, axis=1), 1, atol=1e-6)
            assert np.all(np.abs(w) == 1)
            for normal, u_axis in FACES:
                on = np.all(np.abs(n - normal) < 1e-5, axis=1)
                if not on.any():
                    continue
                v_axis = np.cross(normal, u_axis)
                # tangent: direction of increasing u; bitangent: up the image (-v in glTF)
                assert np.allclose(t[on], u_axis, atol=1e-5)
                bitangent = np.cross(n[on], t[on]) * w[on, None]
                assert np.allclose(bitangent, -v_axis, atol=1e-5)
                checked += int(on.sum())
    assert checked > 100


def test_interior_material_per_mesh_and_per_request(tmp_path: Path) -> None:
    (tmp_path / "box.obj").write_bytes(box_obj("box.mtl", "wood"))
    (tmp_path / "box.mtl").write_bytes(
        b"newmtl wood\nKd 0.6 0.4 0.2\n\nnewmtl cleave:interior\nKd 0.1 0.9 0.1\n"
    )
    pm = load_prepared(tmp_path / "box.obj")
    doc, _ = read_glb(_fracture(pm).to_glb())
    by_name = {m["name"]: m for m in doc["materials"]}
    assert by_name["wood"]["pbrMetallicRoughness"]["baseColorFactor"] == [0.6, 0.4, 0.2, 1.0]
    assert by_name[INTERIOR_NAME]["pbrMetallicRoughness"]["baseColorFactor"] == [
        0.1,
        0.9,
        0.1,
        1.0,
    ]
    inside = png((8, 8), seed=7)
    opts = FractureOptions(
        interior_name="stone",
        interior_colour=(0.3, 0.3, 0.3),
        interior_texture=base64.b64encode(inside).decode(),
    )
    r = _fracture(pm, opts)
    doc, chunk = read_glb(r.to_glb())
    stone = next(m for m in doc["materials"] if m["name"] == "stone")
    assert stone["pbrMetallicRoughness"]["baseColorFactor"] == [0.3, 0.3, 0.3, 1.0]
    assert _texture_image(doc, chunk, stone["pbrMetallicRoughness"]["baseColorTexture"]) == inside
    assert INTERIOR_NAME not in [m["name"] for m in doc["materials"]]
    frag_doc, frag_chunk = read_glb(r.fragments[0].to_glb())  # the stream's GLBs agree
    assert _images(frag_doc, frag_chunk) == [inside]
    options = r.request["options"]
    assert options["interior_texture"] == "sha256:" + hashlib.sha256(inside).hexdigest()
    assert r.id != _fracture(pm).id  # part of the request's identity
    # repeated fracture of a fragment keeps its materials (and the request's interior)
    again = fracture(r.fragments[0], _pattern(8), FractureRequest(r.fragments[0].center_of_mass))
    names = [m["name"] for m in read_glb(again.to_glb())[0]["materials"]]
    assert names == ["wood", "stone"]


def test_untextured_meshes_keep_flat_grey_and_brown() -> None:
    import trimesh

    data = trimesh.creation.box(extents=(1, 1, 1)).export(file_type="obj").encode()
    pm = prepare_mesh(data, "box.obj", CHEAP)
    doc, _ = read_glb(_fracture(pm).to_glb())
    assert [m["pbrMetallicRoughness"]["baseColorFactor"] for m in doc["materials"]] == [
        GREY,
        BROWN,
    ]
    assert "images" not in doc and "textures" not in doc


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"interior_colour": (1.5, 0, 0)}, "interior_colour"),
        ({"interior_colour": (1, 0)}, "interior_colour"),
        ({"interior_texture": "not base64!"}, "base64"),
        ({"interior_texture": base64.b64encode(b"\x89PNG\r\n\x1a\n" + bytes(20)).decode()}, "PNG"),
        ({"interior_name": ""}, "interior_name"),
    ],
)
def test_bad_interior_options_are_refused(options: dict[str, Any], match: str) -> None:
    with pytest.raises(FractureError, match=match):
        FractureOptions(**options)


def test_textured_spot_comes_back_textured(  # type: ignore[no-untyped-def]
    tmp_path: Path, gltf_validate
) -> None:
    obj, tex = mesh_path("spot.obj"), mesh_path("spot_texture.png")
    (tmp_path / "spot.obj").write_bytes(b"mtllib spot.mtl\nusemtl spot\n" + obj.read_bytes())
    (tmp_path / "spot.mtl").write_bytes(b"newmtl spot\nKd 1 1 1\nmap_Kd spot_texture.png\n")
    shutil.copy(tex, tmp_path / "spot_texture.png")
    pm = load_prepared(tmp_path / "spot.obj")
    r = _fracture(pm, cells=64)
    data = r.to_glb()
    assert _fracture(pm, cells=64).to_glb() == data
    doc, chunk = read_glb(data)
    assert _images(doc, chunk) == [tex.read_bytes()]
    spot = next(m for m in doc["materials"] if m["name"] == "spot")
    assert _texture_image(doc, chunk, spot["pbrMetallicRoughness"]["baseColorTexture"]) == (
        tex.read_bytes()
    )
    ext, cut = _check_primitives(doc, {"spot"})
    assert ext > 0 and cut >= len(r.fragments)
    path = tmp_path / "spot.glb"
    path.write_bytes(data)
    report = gltf_validate(path)
    assert report["issues"]["numErrors"] == 0, report["issues"]["messages"][:5]


def test_cli_reads_the_mtl_beside_the_obj_and_styles_the_interior(tmp_path: Path) -> None:
    from click.testing import CliRunner

    from cleave.cli import cli

    (tmp_path / "box.obj").write_bytes(box_obj("box.mtl", "wood"))
    (tmp_path / "box.mtl").write_bytes(b"newmtl wood\nmap_Kd wood.png\n")
    (tmp_path / "wood.png").write_bytes(BASE)
    (tmp_path / "inside.png").write_bytes(MR)
    out = tmp_path / "box.glb"
    args = ["fracture", str(tmp_path / "box.obj"), "-p", "uniform-64", "--impact", "0,0,0"]
    style = [
        "--interior-colour",
        "0.1,0.2,0.3,0.5",
        "--interior-texture",
        str(tmp_path / "inside.png"),
    ]
    res = CliRunner().invoke(cli, [*args, *style, "-o", str(out), "--json"])
    assert res.exit_code == 0, res.output
    doc, chunk = read_glb(out.read_bytes())
    assert _images(doc, chunk) == [BASE, MR]
    interior = next(m for m in doc["materials"] if m["name"] == INTERIOR_NAME)
    assert interior["pbrMetallicRoughness"]["baseColorFactor"] == [0.1, 0.2, 0.3, 0.5]
    assert interior["alphaMode"] == "BLEND"  # a translucent colour blends
    bad = CliRunner().invoke(cli, [*args, "--interior-colour", "1,2,3", "-o", str(out)])
    assert bad.exit_code == 1 and "interior_colour" in bad.output
