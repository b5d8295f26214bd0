"""Job states live in the store: a restart keeps a finished job's outcome, another app on
the same store answers for a job it did not run, and an unfinished job whose process
stopped reads as failed with a problem saying so."""

from __future__ import annotations

import time
from pathlib import Path

from fastapi.testclient import TestClient

from cleave.api.app import create_app
from cleave.api.config import Settings
from cleave.api.jobs import STALE_SECONDS
from cleave.api.sample import sample_obj
from cleave.store import open_store
from tests.api.test_meshes import wait_job

OBJ = {"content-type": "model/obj"}


def _app(store: Path) -> TestClient:
    settings = Settings(store=str(store), seed=False, warm=False)
    return TestClient(create_app(settings), raise_server_exceptions=False)


def test_a_finished_job_survives_a_restart(tmp_path: Path) -> None:
    with _app(tmp_path / "store") as first:
        r = first.post("/v1/meshes?name=rock", content=sample_obj(), headers=OBJ)
        done = wait_job(first, r.headers["location"])
    assert done["status"] == "succeeded"
    with _app(tmp_path / "store") as again:
        assert again.get(r.headers["location"]).json() == done


def test_another_app_on_the_store_answers_for_the_job(tmp_path: Path) -> None:
    with _app(tmp_path / "store") as one, _app(tmp_path / "store") as other:
        r = one.post("/v1/meshes?name=rock", content=sample_obj(), headers=OBJ)
        seen = wait_job(other, r.headers["location"])  # polled on the replica that did not run it
        assert seen["status"] == "succeeded" and seen["result"]["mesh_id"].startswith("mesh_")
        assert other.get(f"/v1/meshes/{seen['result']['mesh_id']}").status_code == 200


def test_an_unfinished_job_of_a_stopped_process_reads_as_failed(tmp_path: Path) -> None:
    store = open_store(str(tmp_path / "store"))
    job_id = "job_" + "0" * 24
    old = time.time() - STALE_SECONDS - 1
    state = {"id": job_id, "kind": "prepare-mesh", "status": "running", "progress": 0.4}
    state |= {"stage": "decompose", "created": old, "started": old, "heartbeat": old}
    store.put_job(job_id, state)
    with _app(tmp_path / "store") as client:
        job = client.get(f"/v1/jobs/{job_id}").json()
        assert job["status"] == "failed" and job["progress"] == 0.4
        assert job["error"]["type"] == "urn:cleave:problem:job-interrupted"
        state["heartbeat"] = time.time()  # a live replica's job is reported as it is
        store.put_job(job_id, state)
        assert client.get(f"/v1/jobs/{job_id}").json()["status"] == "running"
        assert client.get("/v1/jobs/job_" + "1" * 24).status_code == 404
