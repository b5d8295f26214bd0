"""``/v1/meshes``: upload (raw and multipart) as a job, get, list, download, delete."""

from __future__ import annotations

import time
from typing import Any

from fastapi.testclient import TestClient

from cleave.api.sample import sample_obj
from tests.api.conftest import AppClient, assert_problem
from tests.conftest import mesh_path


def wait_job(client: TestClient, location: str, timeout: float = 60.0) -> dict[str, Any]:
    """Poll a job until it finishes (bounded)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        job: dict[str, Any] = client.get(location).json()
        assert 0.0 <= job["progress"] <= 1.0
        if job["status"] in ("succeeded", "failed"):
            return job
        time.sleep(0.05)
    raise AssertionError(f"job {location} did not finish in {timeout} s")


def test_raw_upload_runs_a_job(client: TestClient) -> None:
    r = client.post(
        "/v1/meshes?name=rock", content=sample_obj(), headers={"content-type": "model/obj"}
    )
    assert r.status_code == 202, r.text
    assert r.headers["location"] == f"/v1/jobs/{r.json()['id']}"
    assert r.json()["status"] in ("queued", "running", "succeeded")
    job = wait_job(client, r.headers["location"])
    assert job["status"] == "succeeded" and job["progress"] == 1.0
    mid = job["result"]["mesh_id"]
    assert job["result"]["location"] == f"/v1/meshes/{mid}"
    info = client.get(f"/v1/meshes/{mid}")
    assert info.status_code == 200
    body = info.json()
    assert body["id"] == mid and body["status"] == "ready" and body["name"] == "rock"
    assert body["triangles"] == 1280 and body["diagnosis"]["boundary_edges"] == 0
    assert body["decomposition"]["coverage"] > 0.999
    assert info.headers["etag"] == f'"{mid}.json"'
    assert (
        client.get(f"/v1/meshes/{mid}", headers={"if-none-match": info.headers["etag"]}).status_code
        == 304
    )
    assert [m["id"] for m in client.get("/v1/meshes").json()["meshes"]] == [mid]
    artifact = client.get(f"/v1/meshes/{mid}/file")
    assert artifact.status_code == 200 and artifact.content.startswith(b"CLVMESH\n")
    # Same bytes, same parameters: same ID, the job finishes without preparing again.
    again = wait_job(
        client,
        client.post(
            "/v1/meshes", content=sample_obj(), headers={"content-type": "application/octet-stream"}
        ).headers["location"],
    )
    assert again["result"]["mesh_id"] == mid


def test_multipart_upload_of_a_real_mesh(client: TestClient) -> None:
    path = mesh_path("cow.obj")
    files = {"file": (path.name, path.read_bytes(), "application/octet-stream")}
    r = client.post("/v1/meshes", files=files)
    assert r.status_code == 202, r.text
    job = wait_job(client, r.headers["location"])
    assert job["status"] == "succeeded", job
    info = client.get(job["result"]["location"]).json()
    assert info["source"]["format"] == "obj" and info["diagnosis"]["bodies"] == 1
    assert info["volume"] > 0


def test_delete(client: TestClient) -> None:
    r = client.post("/v1/meshes", content=sample_obj(), headers={"content-type": "model/obj"})
    mid = wait_job(client, r.headers["location"])["result"]["mesh_id"]
    assert client.delete(f"/v1/meshes/{mid}").status_code == 204
    assert_problem(client.get(f"/v1/meshes/{mid}"), 404, "not-found", mid)
    assert_problem(client.delete(f"/v1/meshes/{mid}"), 404, "not-found", mid)


def test_flat_mesh_is_refused_by_the_job(client: TestClient) -> None:
    path = mesh_path("woody.obj")
    r = client.post("/v1/meshes", content=path.read_bytes(), headers={"content-type": "model/obj"})
    assert r.status_code == 202
    job = wait_job(client, r.headers["location"])
    assert job["status"] == "failed" and job["result"] is None
    problem = job["error"]
    assert problem["status"] == 422 and problem["type"] == "urn:cleave:problem:mesh-refused"
    assert problem["detail"] and "Traceback" not in problem["detail"]


def test_unreadable_and_empty_uploads(client: TestClient) -> None:
    r = client.post(
        "/v1/meshes",
        content=b"\x00\x01garbage",
        headers={"content-type": "application/octet-stream"},
    )
    assert_problem(r, 422, "bad-mesh-file", "unrecognised mesh data")
    r = client.post("/v1/meshes", content=b"", headers={"content-type": "model/obj"})
    assert_problem(r, 422, "bad-mesh-file", "empty")
    r = client.post("/v1/meshes", files={"other": ("a.obj", b"v 0 0 0")})
    assert_problem(r, 422, "validation-error", "field 'file'")


def test_wrong_media_type(client: TestClient) -> None:
    r = client.post("/v1/meshes", content=b"v 0 0 0", headers={"content-type": "image/png"})
    body = assert_problem(r, 415, "unsupported-media-type", "image/png")
    assert "model/obj" in body["accepted"] and "multipart/form-data" in body["accepted"]


def test_triangle_limit_before_heavy_work(make_client: AppClient) -> None:
    small = make_client(max_triangles=1000)
    r = small.post("/v1/meshes", content=sample_obj(), headers={"content-type": "model/obj"})
    body = assert_problem(r, 413, "mesh-too-large", "1280", "1000")
    assert body["instance"] == "/v1/meshes"


def test_unknown_ids(client: TestClient) -> None:
    assert_problem(client.get("/v1/meshes/mesh_" + "1" * 32), 404, "not-found")
    assert_problem(client.get("/v1/meshes/sample"), 404, "not-found")
    assert_problem(client.get("/v1/jobs/job_" + "0" * 24), 404, "not-found", "no job")
    assert_problem(client.get("/v1/meshes/..%2F..%2Fpasswd"), 404, "not-found")
    assert_problem(client.get("/v1/meshes/mesh_../x"), 404, "not-found")
    assert_problem(client.get("/v1/jobs/not-a-job"), 422, "validation-error", "job_id")
