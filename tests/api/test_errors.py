"""Cross-cutting error paths: API key, body limits, overload, readiness, internal errors,
routing errors; every one a problem+json body."""

from __future__ import annotations

import threading
from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient

from cleave.api.sample import sample_obj
from tests.api.conftest import AppClient, assert_problem

PARAMS = {"kind": "uniform", "cells": 8}


def test_api_key_guards_writes_only(make_client: AppClient) -> None:
    c = make_client(api_key="s3cret")
    r = c.post("/v1/patterns", json=PARAMS)
    body = assert_problem(r, 401, "unauthorized", "API key")
    assert r.headers["www-authenticate"].startswith("Bearer")
    assert body["instance"] == "/v1/patterns"
    r = c.post("/v1/patterns", json=PARAMS, headers={"authorization": "Bearer wrong"})
    assert_problem(r, 401, "unauthorized", "not valid")
    r = c.post("/v1/meshes", content=sample_obj(), headers={"content-type": "model/obj"})
    assert_problem(r, 401, "unauthorized")
    r = c.delete("/v1/meshes/mesh_" + "0" * 32)
    assert_problem(r, 401, "unauthorized")
    r = c.post("/v1/meshes/sample/fracture", json={"pattern": "glass", "impact": [0, 0, 0]})
    assert_problem(r, 401, "unauthorized")
    assert (
        c.post("/v1/patterns", json=PARAMS, headers={"authorization": "Bearer s3cret"}).status_code
        == 201
    )
    assert c.post("/v1/patterns", json=PARAMS, headers={"x-api-key": "s3cret"}).status_code == 200
    assert c.get("/v1/patterns").status_code == 200  # reads stay open


def test_body_limit_by_content_length(make_client: AppClient) -> None:
    c = make_client(max_body_bytes=1000)
    r = c.post("/v1/meshes", content=b"v 0 0 0\n" * 200, headers={"content-type": "model/obj"})
    body = assert_problem(r, 413, "payload-too-large", "1000 bytes")
    assert body["limit"] == 1000
    r = c.post(
        "/v1/meshes/sample/fracture",
        content=b" " * 2000,
        headers={"content-type": "application/json"},
    )
    assert_problem(r, 413, "payload-too-large", "1000 bytes")


def _chunks(total: int, size: int = 256) -> Iterator[bytes]:
    sent = 0
    while sent < total:
        yield b"v 0 0 0\n"[: min(8, total - sent)] * (size // 8)
        sent += size


def test_body_limit_counts_chunked_uploads(make_client: AppClient) -> None:
    c = make_client(max_body_bytes=1000)
    for path, kind in (
        ("/v1/meshes", "model/obj"),
        ("/v1/patterns", "application/vnd.cleave.pattern"),
        ("/v1/meshes/sample/fracture", "application/json"),
    ):
        r = c.post(path, content=_chunks(4096), headers={"content-type": kind})
        assert "content-length" not in {k.lower() for k in r.request.headers}
        assert r.request.headers.get("transfer-encoding") == "chunked"
        assert_problem(r, 413, "payload-too-large", "1000 bytes")


def test_overload_is_503_with_retry_after(make_client: AppClient) -> None:
    c = make_client(workers=1, queue_size=0, retry_after=7)
    core = c.app.state.core  # type: ignore[attr-defined]
    release = threading.Event()
    blocker = core.pool.submit(release.wait, 30)
    try:
        r = c.post("/v1/patterns", json=PARAMS)
        body = assert_problem(r, 503, "overloaded", "busy", "retry")
        assert r.headers["retry-after"] == "7"
        assert body["status"] == 503
        r = c.post("/v1/meshes", content=sample_obj(), headers={"content-type": "model/obj"})
        assert_problem(r, 503, "overloaded")
        assert r.headers["retry-after"] == "7"
    finally:
        release.set()
        blocker.result(timeout=10)
    assert c.post("/v1/patterns", json=PARAMS).status_code == 201


def test_readiness(make_client: AppClient) -> None:
    c = make_client()
    assert c.get("/healthz").json() == {"status": "ok"}
    ready = c.get("/readyz")
    assert ready.status_code == 200 and ready.json()["status"] == "ready"
    c.app.state.core.warm = False  # type: ignore[attr-defined]
    r = c.get("/readyz")
    assert_problem(r, 503, "warming-up", "warming up")
    assert r.headers["retry-after"]


def test_internal_error_hides_the_traceback(
    client: TestClient, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    core = client.app.state.core  # type: ignore[attr-defined]

    def boom() -> None:
        raise RuntimeError("password=hunter2 in /srv/secret.py")

    monkeypatch.setattr(core.store, "list", lambda kind: boom())
    r = client.get("/v1/patterns")
    body = assert_problem(r, 500, "internal-error", "reference")
    assert "hunter2" not in r.text and "secret.py" not in r.text
    assert body["reference"] in caplog.text and "hunter2" in caplog.text


def test_storage_failure_is_503(client: TestClient, monkeypatch: pytest.MonkeyPatch) -> None:
    from cleave.errors import StoreError

    core = client.app.state.core  # type: ignore[attr-defined]

    def full(*args: object, **kwargs: object) -> None:
        raise StoreError("cannot store pattern: No space left on device")

    monkeypatch.setattr(core.store, "put", full)
    r = client.post("/v1/patterns", json=PARAMS)
    assert_problem(r, 503, "storage-unavailable", "No space left")


def test_routing_errors(client: TestClient) -> None:
    assert_problem(client.get("/v2/nothing"), 404, "not-found", "/v2/nothing")
    r = client.put("/v1/patterns")
    assert_problem(r, 405, "method-not-allowed", "PUT")
    assert "allow" in {k.lower() for k in r.headers}


def test_metrics_count_requests(client: TestClient) -> None:
    client.get("/v1/patterns")
    client.get("/v1/patterns/pat_" + "0" * 32)
    text = client.get("/metrics").text
    assert 'cleave_http_requests_total{method="GET",route="/v1/patterns",status="200"}' in text
    assert 'route="/v1/patterns/{pattern_id}",status="404"' in text
    assert "cleave_http_request_seconds_bucket" in text
