"""Textured uploads over HTTP: a .zip with an OBJ, its MTL and images, or a GLB with
embedded images; bad companion files are clear problems, never a 5xx; the interior
material is a request option."""

from __future__ import annotations

import base64
import io
import zipfile

from fastapi.testclient import TestClient

from tests.api.conftest import assert_problem
from tests.api.test_meshes import wait_job
from tests.prep.test_materials import BASE, MTL, NORMAL, full_glb
from tests.prep.textured import box_obj, png, read_glb, view_bytes

GLB = "model/gltf-binary"
FRACTURE = {"pattern": "uniform-64", "impact": [0.0, 0.0, 0.0], "direction": [0, 0, 1]}


def _zip(files: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in files.items():
            z.writestr(name, data)
    return buf.getvalue()


def _upload(client: TestClient, data: bytes, media: str) -> dict[str, object]:
    r = client.post("/v1/meshes", content=data, headers={"content-type": media})
    assert r.status_code == 202, r.text
    return wait_job(client, r.headers["location"])


def _images(glb: bytes) -> list[bytes]:
    doc, chunk = read_glb(glb)
    return [view_bytes(doc, chunk, i["bufferView"]) for i in doc.get("images", [])]


def test_zip_upload_comes_back_textured(client: TestClient) -> None:
    data = _zip(
        {
            "box.obj": box_obj("box.mtl", "painted"),
            "box.mtl": MTL,
            "base.png": BASE,
            "normal.png": NORMAL,
        }
    )
    job = _upload(client, data, "application/zip")
    assert job["status"] == "succeeded", job
    mid = job["result"]["mesh_id"]  # type: ignore[index]
    info = client.get(f"/v1/meshes/{mid}").json()
    assert any("emit.png" in r for r in info["repairs"])  # not in the zip: noted
    r = client.post(f"/v1/meshes/{mid}/fracture", json=FRACTURE, headers={"accept": GLB})
    assert r.status_code == 200, r.text
    assert _images(r.content) == [BASE, NORMAL]


def test_glb_with_embedded_images_and_an_interior_texture(client: TestClient) -> None:
    job = _upload(client, full_glb(), GLB)
    mid = job["result"]["mesh_id"]  # type: ignore[index]
    inside = png((4, 4), seed=11)
    body = {
        **FRACTURE,
        "options": {
            "interior_colour": [0.2, 0.3, 0.4],
            "interior_name": "stone",
            "interior_texture": base64.b64encode(inside).decode(),
        },
    }
    r = client.post(f"/v1/meshes/{mid}/fracture", json=body, headers={"accept": GLB})
    assert r.status_code == 200, r.text
    images = _images(r.content)
    assert inside in images and BASE in images
    doc, _ = read_glb(r.content)
    stone = next(m for m in doc["materials"] if m["name"] == "stone")
    assert stone["pbrMetallicRoughness"]["baseColorFactor"] == [0.2, 0.3, 0.4, 1.0]


def test_bad_companion_files_and_options_are_problems(client: TestClient) -> None:
    corrupt = _zip({"box.obj": box_obj("box.mtl", "painted"), "box.mtl": MTL, "base.png": b"x"})
    job = _upload(client, corrupt, "application/zip")
    assert job["status"] == "failed"
    problem = job["error"]
    assert problem["status"] == 422 and "base.png" in problem["detail"]  # type: ignore[index]
    two = _zip({"a.obj": box_obj(None, None), "b.obj": box_obj(None, None)})
    assert _upload(client, two, "application/zip")["error"]["status"] == 422  # type: ignore[index]
    mid = _upload(client, full_glb(), GLB)["result"]["mesh_id"]  # type: ignore[index]
    bad_image = {"interior_texture": base64.b64encode(b"not an image").decode()}
    r = client.post(f"/v1/meshes/{mid}/fracture", json={**FRACTURE, "options": bad_image})
    assert_problem(r, 422, "bad-fracture-request", "interior_texture")
    bad_colour = {"interior_colour": [2, 0, 0]}
    r = client.post(f"/v1/meshes/{mid}/fracture", json={**FRACTURE, "options": bad_colour})
    assert r.status_code == 422 and "interior_colour" in r.text
