"""Import of materials and textures: glTF PBR descriptions, OBJ/MTL mapping, companion
files (folder, .zip), the artifact round trip, the mesh ID, and refusals / fallbacks."""

from __future__ import annotations

import hashlib
import io
import shutil
import zipfile
from pathlib import Path

import pytest

from cleave.errors import MeshFormatError, MeshLimitError
from cleave.prep import DecomposeParams, PrepareParams, from_bytes, load_mesh, prepare_mesh
from cleave.prep import to_bytes as artifact_bytes
from cleave.prep.artifact import FORMAT_VERSION
from cleave.prep.materials import (
    CLAMP_TO_EDGE,
    INTERIOR_NAME,
    MAX_IMAGE_SIDE,
    MIRRORED_REPEAT,
    REPEAT,
    Material,
    MaterialSet,
    Sampler,
    read_image,
)
from cleave.prep.resources import FolderResources
from tests.conftest import mesh_path
from tests.prep.textured import box_glb, box_obj, jpeg, png

CHEAP = PrepareParams(decomposition=DecomposeParams(max_pieces=4))

BASE, MR, NORMAL, OCC, EMIT = png(seed=1), png(seed=2), png(seed=3), jpeg(seed=4), png(seed=5)


def full_glb() -> bytes:
    """The box with a material using every kept feature on four faces, a plain one on two."""
    materials = [
        {
            "name": "painted",
            "pbrMetallicRoughness": {
                "baseColorFactor": [0.9, 0.8, 0.7, 0.6],
                "baseColorTexture": {"index": 0},
                "metallicFactor": 0.25,
                "roughnessFactor": 0.75,
                "metallicRoughnessTexture": {"index": 1, "texCoord": 0},
            },
            "normalTexture": {"index": 2, "scale": 0.8},
            "occlusionTexture": {"index": 3, "strength": 0.7},
            "emissiveFactor": [0.1, 0.2, 0.3],
            "emissiveTexture": {"index": 4},
            "alphaMode": "MASK",
            "alphaCutoff": 0.4,
            "doubleSided": True,
        },
        {"name": "plain", "pbrMetallicRoughness": {"baseColorFactor": [0.1, 0.2, 0.3, 1.0]}},
    ]
    textures = [
        {"source": 0, "sampler": 0},
        {"source": 1, "sampler": 1},
        {"source": 2},
        {"source": 3, "sampler": 0},
        {"source": 4, "sampler": 1},
    ]
    samplers = [
        {"magFilter": 9729, "minFilter": 9987, "wrapS": 33071, "wrapT": 33648},
        {"magFilter": 9728},
    ]
    images = [
        (BASE, "image/png"),
        (MR, "image/png"),
        (NORMAL, "image/png"),
        (OCC, "image/jpeg"),
        (EMIT, "image/png"),
    ]
    return box_glb(materials, textures, samplers, images, (0, 0, 1, 0, 1, 0))


def test_glb_materials_keep_every_pbr_factor_texture_sampler_and_image() -> None:
    mesh = load_mesh(full_glb(), "box.glb")
    assert mesh.material_names == ("painted", "plain")
    assert mesh.material_set is not None and mesh.material_notes == ()
    painted, plain = mesh.material_set.materials
    assert painted is not None and plain is not None
    assert painted.base_color == (0.9, 0.8, 0.7, 0.6)
    assert (painted.metallic, painted.roughness) == (0.25, 0.75)
    assert (painted.normal_scale, painted.occlusion_strength) == (0.8, 0.7)
    assert painted.emissive == (0.1, 0.2, 0.3)
    assert (painted.alpha_mode, painted.alpha_cutoff, painted.double_sided) == ("MASK", 0.4, True)
    textures = dict(painted.textures())
    assert [textures[s].image.data for s in textures] == [BASE, MR, NORMAL, OCC, EMIT]
    assert textures["occlusion_texture"].image.mime_type == "image/jpeg"
    linear = Sampler(9729, 9987, CLAMP_TO_EDGE, MIRRORED_REPEAT)
    assert textures["base_color_texture"].sampler == linear
    assert textures["occlusion_texture"].sampler == linear
    assert textures["metallic_roughness_texture"].sampler == Sampler(9728, None, REPEAT, REPEAT)
    assert textures["normal_texture"].sampler == Sampler()  # no sampler: glTF's defaults
    assert all(t.tex_coord == 0 for t in textures.values())
    assert plain.base_color == (0.1, 0.2, 0.3, 1.0) and not list(plain.textures())
    assert (plain.metallic, plain.roughness) == (1.0, 1.0)  # glTF defaults
    # the faces keep their material: four painted faces (8 triangles), two plain
    assert sorted(mesh.materials.tolist()) == [0] * 8 + [1] * 4


def test_artifact_round_trip_keeps_materials_and_image_bytes() -> None:
    p = prepare_mesh(full_glb(), "box.glb", CHEAP)
    data = artifact_bytes(p)
    assert data[8] == FORMAT_VERSION == 2
    q = from_bytes(data)
    assert q.surface.material_set is not None and p.surface.material_set is not None
    assert q.surface.material_set.to_json() == p.surface.material_set.to_json()
    got = [i.data for i in q.surface.material_set.images()]
    assert got == [BASE, MR, NORMAL, OCC, EMIT]
    assert artifact_bytes(q) == data  # canonical


def test_artifact_with_a_tampered_image_hash_is_refused() -> None:
    p = prepare_mesh(full_glb(), "box.glb", CHEAP)
    data = bytearray(artifact_bytes(p))
    digest = hashlib.sha256(BASE).hexdigest().encode()
    at = data.index(digest)
    data[at : at + 4] = b"0000"
    body = bytes(data[:-32])
    with pytest.raises(MeshFormatError, match="hash"):
        from_bytes(body + hashlib.sha256(body).digest())


def test_duplicate_and_missing_glb_material_names_stay_distinct() -> None:
    materials = [{"name": "x"}, {"name": "x"}, {}]
    mesh = load_mesh(box_glb(materials, face_materials=(0, 1, 2, 0, 1, 2)), "box.glb")
    assert sorted(mesh.material_names) == ["material.2", "x.0", "x.1"]


def test_a_texture_on_another_uv_set_is_dropped_with_a_note() -> None:
    materials = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "texCoord": 1}}}]
    data = box_glb(materials, [{"source": 0}], None, [(BASE, "image/png")])
    mesh = load_mesh(data, "box.glb")
    assert mesh.material_set is not None
    assert mesh.material_set.materials[0].base_color_texture is None  # type: ignore[union-attr]
    assert any("TEXCOORD_1" in n for n in mesh.material_notes)


@pytest.mark.parametrize(
    ("image", "mime", "error", "match"),
    [
        (BASE[:60], "image/png", MeshFormatError, "corrupted PNG"),
        (b"GIF89a" + bytes(40), "image/gif", MeshFormatError, "not a PNG or JPEG|GIF"),
        (b"not an image at all", "image/png", MeshFormatError, "not a PNG or JPEG"),
    ],
)
def test_a_corrupt_or_foreign_glb_image_is_refused(
    image: bytes, mime: str, error: type[Exception], match: str
) -> None:
    materials = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
    data = box_glb(materials, [{"source": 0}], None, [(image, mime)])
    with pytest.raises(error, match=match):
        load_mesh(data, "box.glb")


def test_images_are_checked_before_decoding() -> None:
    big = png((MAX_IMAGE_SIDE + 1, 1), mode="L")
    with pytest.raises(MeshLimitError, match="pixels"):
        read_image(big, "wide")
    with pytest.raises(MeshLimitError, match="bytes"):
        read_image(BASE, "small limit", max_bytes=10)
    assert read_image(OCC, "jpeg").mime_type == "image/jpeg"


MTL = b"""# every statement Cleave maps
newmtl painted
Kd 0.5 0.25 1.5
d 0.5
Ke 0.1 0.2 0.3
Ns 250
Pm 0.3
map_Kd -clamp on -s 2 3 1 -o 0.25 0.5 base.png
map_Ke emit.png
norm -bm 0.5 normal.png
map_Ks specular.png

newmtl cleave:interior
Kd 0.2 0.4 0.6
map_Kd inside.png
"""


def _obj_folder(tmp_path: Path, mtl: bytes | None = MTL) -> Path:
    (tmp_path / "box.obj").write_bytes(box_obj("box.mtl", "painted"))
    if mtl is not None:
        (tmp_path / "box.mtl").write_bytes(mtl)
    for name, data in (("base.png", BASE), ("emit.png", EMIT), ("normal.png", NORMAL)):
        (tmp_path / name).write_bytes(data)
    (tmp_path / "inside.png").write_bytes(MR)
    return tmp_path


def test_mtl_statements_map_to_gltf_materials(tmp_path: Path) -> None:
    folder = _obj_folder(tmp_path)
    res = FolderResources(folder)
    mesh = load_mesh((folder / "box.obj").read_bytes(), "box.obj", None, res)
    assert mesh.material_names == ("painted", INTERIOR_NAME)  # the interior: no triangles
    assert mesh.material_set is not None
    painted, interior = mesh.material_set.materials
    assert painted is not None and interior is not None
    assert painted.base_color == (0.5, 0.25, 1.0, 0.5)  # Kd clamped to [0, 1], d alpha
    assert painted.alpha_mode == "BLEND"
    assert painted.emissive == (0.1, 0.2, 0.3) and painted.metallic == 0.3
    assert painted.roughness == pytest.approx(1 - (250 / 1000) ** 0.5)
    base = painted.base_color_texture
    assert base is not None and base.image.data == BASE
    assert base.sampler == Sampler(None, None, CLAMP_TO_EDGE, CLAMP_TO_EDGE)
    assert base.transform == (0.25, 1 - 3 - 0.5, 0.0, 2.0, 3.0)  # v flipped to glTF's
    assert painted.emissive_texture is not None and painted.emissive_texture.image.data == EMIT
    normal = painted.normal_texture
    assert normal is not None and normal.image.data == NORMAL and painted.normal_scale == 0.5
    assert any("map_ks" in n for n in mesh.material_notes)
    assert interior.base_color == (0.2, 0.4, 0.6, 1.0)
    assert interior.base_color_texture is not None
    assert interior.base_color_texture.image.data == MR
    assert dict(mesh.resources) == {
        n: hashlib.sha256((folder / n).read_bytes()).hexdigest()
        for n in ("box.mtl", "base.png", "emit.png", "normal.png", "inside.png")
    }


def test_the_mesh_id_covers_the_companion_files(tmp_path: Path) -> None:
    folder = _obj_folder(tmp_path)
    obj = (folder / "box.obj").read_bytes()
    first = prepare_mesh(obj, "box.obj", CHEAP, resources=FolderResources(folder))
    again = prepare_mesh(obj, "box.obj", CHEAP, resources=FolderResources(folder))
    assert first.id == again.id
    assert set(first.source["resources"]) >= {"box.mtl", "base.png"}
    (folder / "base.png").write_bytes(png(seed=9))
    changed = prepare_mesh(obj, "box.obj", CHEAP, resources=FolderResources(folder))
    assert changed.id != first.id
    lone = prepare_mesh(obj, "box.obj", CHEAP)
    assert lone.id not in (first.id, changed.id) and lone.surface.material_set is None


def test_missing_library_or_texture_falls_back_to_flat_with_notes(tmp_path: Path) -> None:
    folder = _obj_folder(tmp_path, mtl=None)
    obj = (folder / "box.obj").read_bytes()
    p = prepare_mesh(obj, "box.obj", CHEAP, resources=FolderResources(folder))
    assert p.surface.material_set is None
    assert any("material library 'box.mtl' not found" in r for r in p.repairs)
    (folder / "box.mtl").write_bytes(MTL)
    (folder / "normal.png").unlink()
    p = prepare_mesh(obj, "box.obj", CHEAP, resources=FolderResources(folder))
    assert p.surface.material_set is not None
    painted = p.surface.material_set.materials[0]
    assert painted is not None and painted.normal_texture is None
    assert painted.base_color_texture is not None
    assert any("'normal.png'" in r and "not found" in r for r in p.repairs)


def test_corrupt_texture_or_library_is_refused_clearly(tmp_path: Path) -> None:
    folder = _obj_folder(tmp_path)
    obj = (folder / "box.obj").read_bytes()
    (folder / "base.png").write_bytes(BASE[: len(BASE) // 2])
    with pytest.raises(MeshFormatError, match="texture 'base.png' of material 'painted'"):
        load_mesh(obj, "box.obj", None, FolderResources(folder))
    (folder / "base.png").write_bytes(BASE)
    (folder / "box.mtl").write_bytes(b"newmtl painted\nKd red green blue\n")
    with pytest.raises(MeshFormatError, match="malformed MTL.*Kd"):
        load_mesh(obj, "box.obj", None, FolderResources(folder))


def test_companion_files_outside_the_folder_are_not_read(tmp_path: Path) -> None:
    inner = tmp_path / "inner"
    inner.mkdir()
    (tmp_path / "secret.png").write_bytes(BASE)
    (inner / "box.obj").write_bytes(box_obj("box.mtl", "m"))
    (inner / "box.mtl").write_bytes(b"newmtl m\nmap_Kd ../secret.png\n")
    res = FolderResources(inner)
    mesh = load_mesh((inner / "box.obj").read_bytes(), "box.obj", None, res)
    assert mesh.material_set is not None
    assert mesh.material_set.materials[0].base_color_texture is None  # type: ignore[union-attr]
    assert "../secret.png" not in dict(mesh.resources)


def _zip(files: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in files.items():
            z.writestr(name, data)
    return buf.getvalue()


def test_a_zip_upload_brings_the_obj_its_library_and_textures() -> None:
    files = {
        "model/box.obj": box_obj("box.mtl", "painted"),
        "model/box.mtl": MTL,
        "model/base.png": BASE,
        "model/EMIT.PNG": EMIT,  # matched case-insensitively
        "model/normal.png": NORMAL,
    }
    data = _zip(files)
    p = prepare_mesh(data, "upload.zip", CHEAP)
    assert p.source["sha256"] == hashlib.sha256(data).hexdigest()  # the upload's bytes
    assert "resources" not in p.source
    assert p.surface.material_set is not None
    painted = p.surface.material_set.materials[0]
    assert painted is not None
    assert [t.image.data for _, t in painted.textures()] == [BASE, NORMAL, EMIT]
    assert any("inside.png" in r for r in p.repairs)  # absent from the zip: noted


@pytest.mark.parametrize(
    ("files", "error", "match"),
    [
        ({"a.obj": box_obj(None, None), "b.obj": box_obj(None, None)}, MeshFormatError, "one"),
        ({"readme.txt": b"no mesh"}, MeshFormatError, "exactly one mesh"),
    ],
)
def test_bad_zip_uploads_are_refused(
    files: dict[str, bytes], error: type[Exception], match: str
) -> None:
    with pytest.raises(error, match=match):
        load_mesh(_zip(files), "upload.zip")


def test_zip_sizes_are_checked_before_inflating() -> None:
    bomb = _zip({"box.obj": box_obj(None, None), "pad.bin": bytes(2_000_000)})
    assert len(bomb) < 100_000
    from cleave.prep import Limits

    with pytest.raises(MeshLimitError, match="inflates"):
        load_mesh(bomb, "upload.zip", Limits(max_file_bytes=1_000_000))
    with pytest.raises(MeshFormatError, match="malformed .zip"):
        load_mesh(b"PK\x03\x04" + bytes(100), None)


def test_material_set_json_is_validated() -> None:
    ok = MaterialSet((Material("m", (1, 0, 0, 1)), None))
    assert MaterialSet.from_json(ok.to_json(), []).to_json() == ok.to_json()
    with pytest.raises(MeshFormatError, match=r"\[0, 1\]"):
        Material("m", (2, 0, 0, 1))
    with pytest.raises(MeshFormatError, match="alpha mode"):
        Material("m", alpha_mode="GLASS")
    with pytest.raises(MeshFormatError, match="wrap"):
        Sampler(wrap_s=1)


def test_textured_spot_through_an_mtl_beside_it(tmp_path: Path) -> None:
    obj, tex = mesh_path("spot.obj"), mesh_path("spot_texture.png")
    (tmp_path / "spot.obj").write_bytes(b"mtllib spot.mtl\nusemtl spot\n" + obj.read_bytes())
    (tmp_path / "spot.mtl").write_bytes(b"newmtl spot\nKd 1 1 1\nmap_Kd spot_texture.png\n")
    shutil.copy(tex, tmp_path / "spot_texture.png")
    res = FolderResources(tmp_path)
    mesh = load_mesh((tmp_path / "spot.obj").read_bytes(), "spot.obj", None, res)
    assert mesh.material_names == ("spot",) and mesh.corner_uvs is not None
    assert mesh.material_set is not None
    spot = mesh.material_set.materials[0]
    assert spot is not None and spot.base_color_texture is not None
    assert spot.base_color_texture.image.data == tex.read_bytes()
    assert (spot.base_color_texture.image.width, spot.base_color_texture.image.height) == (
        1024,
        1024,
    )


def test_mtl_parsing_tolerates_bom_tabs_comments_and_stray_statements() -> None:
    from cleave.prep.material_import import parse_mtl

    text = "\ufeff# exported\nillum 2\nnewmtl a b\n\tKd\t0.1  0.2 0.3\nmap_Kd my tex.png\n"
    assert parse_mtl(text.encode("utf-8")) == {
        "a b": {"kd": "0.1  0.2 0.3", "map_kd": "my tex.png"}
    }
