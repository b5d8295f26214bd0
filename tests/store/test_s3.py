"""The S3 backend's own claims, on a real MinIO: first writer wins across replicas,
atomic visibility, configuration through ``open_store`` and the settings, clear errors,
and two service instances sharing one bucket."""

from __future__ import annotations

import hashlib
import threading
import time
import uuid
import warnings
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import boto3  # type: ignore[import-untyped]
import httpx
import pytest
from click.testing import CliRunner

from cleave.api.app import create_app
from cleave.api.config import Settings
from cleave.api.sample import sample_obj
from cleave.cli import cli
from cleave.errors import NotFoundError, StoreError
from cleave.store import open_store
from cleave.store.s3 import S3AccessError, S3Options, S3Store, S3UnreachableError, parse_url
from tests.live_server import free_port, start_server
from tests.store.conftest import Minio

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

import cleave_patterns as cp

ID = "pat_" + "ab" * 16


def raw_client(minio: Minio) -> Any:
    return boto3.client(
        "s3",
        endpoint_url=minio.endpoint,
        aws_access_key_id=minio.access_key,
        aws_secret_access_key=minio.secret_key,
        region_name="us-east-1",
    )


def s3_env(monkeypatch: pytest.MonkeyPatch, minio: Minio) -> None:
    """What a deployment sets: the endpoint for Cleave, the credentials for boto3."""
    monkeypatch.setenv("CLEAVE_S3_ENDPOINT", minio.endpoint)
    monkeypatch.setenv("AWS_ACCESS_KEY_ID", minio.access_key)
    monkeypatch.setenv("AWS_SECRET_ACCESS_KEY", minio.secret_key)
    monkeypatch.delenv("AWS_PROFILE", raising=False)
    monkeypatch.delenv("AWS_SESSION_TOKEN", raising=False)


def test_first_writer_wins_across_replicas(minio: Minio, s3_prefix: str) -> None:
    """Different bytes under one ID (not content addressing, but possible): every put
    returns the one stored artifact, and its bytes are the ones its record describes."""
    replicas = [minio.store(s3_prefix) for _ in range(3)]
    barrier = threading.Barrier(9)

    def put(i: int) -> Any:
        barrier.wait()
        return replicas[i % 3].put("patterns", ID, b"writer %d" % i, {"writer": i})

    with ThreadPoolExecutor(9) as pool:
        results = list(pool.map(put, range(9)))
    winner = results[0]
    assert all(r == winner for r in results), results
    for replica in replicas:
        data = replica.get("patterns", ID)
        assert data == b"writer %d" % winner.meta["writer"]
        assert hashlib.sha256(data).hexdigest() == winner.sha256
    # The losers' blobs are orphans; a delete removes them with the artifact.
    replicas[0].delete("patterns", ID)
    listed = raw_client(minio).list_objects_v2(Bucket=minio.bucket, Prefix=s3_prefix)
    assert listed.get("Contents", []) == []


def test_heavy_records_are_cached_up_to_a_bound(
    minio: Minio, s3_prefix: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Fragments (many, heavy metadata) are cached up to CACHED_RECORDS per kind, the
    least recently remembered dropped; listings and reads still see every one."""
    import cleave.store.s3 as s3

    monkeypatch.setattr(s3, "CACHED_RECORDS", 3)
    store = minio.store(s3_prefix)
    ids = ["frg_" + hashlib.sha256(bytes([i])).hexdigest()[:24] for i in range(6)]
    for i, fid in enumerate(ids):
        store.put("fragments", fid, b"glb %d" % i, {"n": i})
        store.put("patterns", "pat_" + fid[4:] + "0" * 8, b"p", {"n": i})
    assert len(store._cache["fragments"]) == 3
    assert len(store._cache["patterns"]) == 6  # listed kinds: all of them
    assert [a.meta["n"] for a in store.list("fragments")] == [ids.index(f) for f in sorted(ids)]
    assert all(store.info("fragments", f).meta == {"n": i} for i, f in enumerate(ids))


def test_an_artifact_exists_only_once_its_record_is_written(minio: Minio, s3_prefix: str) -> None:
    store = minio.store(s3_prefix)
    digest = hashlib.sha256(b"half written").hexdigest()
    # A put interrupted between the blob and the record leaves only the blob.
    raw_client(minio).put_object(
        Bucket=minio.bucket, Key=f"{s3_prefix}/blobs/patterns/{ID}/{digest}", Body=b"half written"
    )
    assert not store.exists("patterns", ID) and store.list("patterns") == []
    with pytest.raises(NotFoundError):
        store.get("patterns", ID)
    assert store.put("patterns", ID, b"half written", {}).sha256 == digest
    assert store.get("patterns", ID) == b"half written"


def test_deletes_are_seen_by_other_replicas(minio: Minio, s3_prefix: str) -> None:
    one, two = minio.store(s3_prefix), minio.store(s3_prefix)
    one.put("meshes", "msh_" + "12" * 8, b"m", {})
    assert two.exists("meshes", "msh_" + "12" * 8)
    one.delete("meshes", "msh_" + "12" * 8)
    assert two.list("meshes") == []  # listings ask the bucket
    with pytest.raises(NotFoundError):
        two.get("meshes", "msh_" + "12" * 8)  # so do reads
    assert not two.exists("meshes", "msh_" + "12" * 8)
    short = minio.store(s3_prefix, record_ttl=0.2)
    one.put("patterns", ID, b"p", {})
    assert short.exists("patterns", ID)
    one.delete("patterns", ID)
    time.sleep(0.3)
    assert not short.exists("patterns", ID)  # a cached record expires


def test_prefixes_are_separate_stores(minio: Minio, s3_prefix: str) -> None:
    a, b = minio.store(f"{s3_prefix}/a"), minio.store(f"{s3_prefix}/b")
    a.put("patterns", ID, b"in a", {})
    assert not b.exists("patterns", ID) and b.list("patterns") == []
    root = minio.store(s3_prefix)
    assert root.list("patterns") == []


def test_listing_pages_through_many_artifacts(minio: Minio, s3_prefix: str) -> None:
    store = minio.store(s3_prefix)
    ids = [f"frg_{i:016x}" for i in range(60)]
    with ThreadPoolExecutor(8) as pool:
        list(pool.map(lambda i: store.put("fragments", i, b"", {}, durable=False), ids))
    paged = minio.store(s3_prefix, page_size=7)  # nine pages
    assert [a.id for a in paged.list("fragments")] == ids


def test_parse_url() -> None:
    assert parse_url("s3://bucket") == ("bucket", "")
    assert parse_url("s3://bucket/a/b/") == ("bucket", "a/b")
    for bad in ("s3://", "s3:///x", "http://bucket/x", "s3://b/x?endpoint=y"):
        with pytest.raises(StoreError, match="not an S3 store URL"):
            parse_url(bad)


def test_open_store_takes_options_from_settings_or_env(
    minio: Minio, s3_prefix: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("AWS_ACCESS_KEY_ID", minio.access_key)
    monkeypatch.setenv("AWS_SECRET_ACCESS_KEY", minio.secret_key)
    settings = Settings(store=f"s3://{minio.bucket}/{s3_prefix}", s3_endpoint=minio.endpoint)
    store = open_store(settings.store, settings)
    assert isinstance(store, S3Store) and store.prefix == f"{s3_prefix}/"
    store.put("patterns", ID, b"x", {})
    s3_env(monkeypatch, minio)
    from_env = open_store(f"s3://{minio.bucket}/{s3_prefix}")
    assert isinstance(from_env, S3Store) and from_env.get("patterns", ID) == b"x"
    env = {"CLEAVE_S3_ENDPOINT": "http://h:1", "CLEAVE_S3_CREATE_BUCKET": "yes"}
    s = Settings.from_env(env, store="s3://b")
    assert S3Options.from_settings(s) == S3Options("http://h:1", None, True)
    assert S3Options.from_env(env) == S3Options("http://h:1", None, True)


def test_a_missing_bucket_is_created_only_when_asked(
    minio: Minio, monkeypatch: pytest.MonkeyPatch
) -> None:
    s3_env(monkeypatch, minio)
    bucket = f"cleave-new-{uuid.uuid4().hex[:8]}"
    with pytest.raises(StoreError, match="does not exist.*CLEAVE_S3_CREATE_BUCKET") as info:
        open_store(f"s3://{bucket}/p")
    assert not isinstance(info.value, (S3AccessError, S3UnreachableError))
    monkeypatch.setenv("CLEAVE_S3_CREATE_BUCKET", "1")
    created = open_store(f"s3://{bucket}/p")
    created.put("patterns", ID, b"x", {})
    monkeypatch.delenv("CLEAVE_S3_CREATE_BUCKET")
    assert open_store(f"s3://{bucket}/p").get("patterns", ID) == b"x"


def test_an_unreachable_endpoint_is_a_clear_error() -> None:
    endpoint = f"http://127.0.0.1:{free_port()}"  # nothing listens there
    started = time.monotonic()
    with pytest.raises(S3UnreachableError) as info:
        S3Store("bucket", "", S3Options(endpoint=endpoint), access_key="a", secret_key="b")
    assert time.monotonic() - started < 30
    message = str(info.value)
    assert endpoint in message and "unreachable" in message and "\n" not in message
    assert isinstance(info.value, StoreError)


def test_wrong_credentials_are_a_clear_error(minio: Minio, s3_prefix: str) -> None:
    with pytest.raises(S3AccessError, match="refused.*AWS_ACCESS_KEY_ID"):
        S3Store(
            minio.bucket,
            s3_prefix,
            S3Options(endpoint=minio.endpoint),
            access_key=minio.access_key,
            secret_key="not-the-secret",
        )


def test_storage_failures_reach_http_clients_as_problems(
    minio: Minio, s3_prefix: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The endpoint goes away after start-up: requests get a 503 problem, no traceback."""
    store = minio.store(s3_prefix)
    store.put("patterns", ID, b"cached", {})
    gone = f"http://127.0.0.1:{free_port()}"
    app = create_app(Settings(seed=False, warm=False), store=store)
    with TestClient(app, raise_server_exceptions=False) as client:
        store._s3 = boto3.client(  # the same store, now pointed at a closed port
            "s3",
            endpoint_url=gone,
            aws_access_key_id="a",
            aws_secret_access_key="b",
            region_name="us-east-1",
        )
        store._where = gone
        for path in ("/v1/patterns", f"/v1/patterns/{ID}/file"):
            r = client.get(path)
            assert r.status_code == 503, r.text
            assert r.headers["content-type"].startswith("application/problem+json")
            body = r.json()
            assert body["type"] == "urn:cleave:problem:storage-unavailable"
            assert "unreachable" in body["detail"] and gone in body["detail"]
            assert "Connection refused" in body["detail"]
            assert "Traceback" not in r.text and "botocore" not in r.text


def test_two_service_instances_share_one_bucket(
    minio: Minio, s3_prefix: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The replicas claim: what one instance stores, the other serves."""
    s3_env(monkeypatch, minio)
    settings = Settings(
        store=f"s3://{minio.bucket}/{s3_prefix}",
        s3_endpoint=minio.endpoint,
        seed=False,
        warm=False,
    )
    one, two = start_server(settings), start_server(settings)
    try:
        with (
            httpx.Client(base_url=one.url, timeout=60) as a,
            httpx.Client(base_url=two.url, timeout=60) as b,
        ):
            pattern = cp.to_bytes(cp.generate(cp.PatternSpec.create("grid", 8, 3, jitter=0.1)))
            up = a.post(
                "/v1/patterns",
                content=pattern,
                headers={"content-type": "application/vnd.cleave.pattern"},
            )
            assert up.status_code == 201, up.text
            pid = up.json()["id"]
            assert b.get(f"/v1/patterns/{pid}/file").content == pattern
            assert [p["id"] for p in b.get("/v1/patterns").json()["patterns"]] == [pid]
            # The same upload through the other instance finds it stored.
            again = b.post(
                "/v1/patterns",
                content=pattern,
                headers={"content-type": "application/vnd.cleave.pattern"},
            )
            assert again.status_code == 200 and again.json()["id"] == pid

            job = a.post(
                "/v1/meshes?name=rock", content=sample_obj(), headers={"content-type": "model/obj"}
            )
            assert job.status_code == 202, job.text
            # the job ran on one, it is polled on the other (job states are in the bucket)
            mid = wait_job(b, job.headers["location"])["result"]["mesh_id"]
            info = b.get(f"/v1/meshes/{mid}")
            assert info.status_code == 200 and info.json()["name"] == "rock"
            assert b.get(f"/v1/meshes/{mid}/file").content.startswith(b"CLVMESH\n")
            assert [m["id"] for m in b.get("/v1/meshes").json()["meshes"]] == [mid]
            # the same fracture on both replicas: the same result and the same bytes
            body = {"pattern": pid, "impact": [0.0, 0.0, 0.7], "seed": 5}
            glb = {"accept": "model/gltf-binary"}
            r1 = a.post(f"/v1/meshes/{mid}/fracture", json=body, headers=glb)
            r2 = b.post(f"/v1/meshes/{mid}/fracture", json={**body, "seed": 6}, headers=glb)
            assert r1.status_code == r2.status_code == 200, (r1.text, r2.text)
            for r, other in ((r1, b), (r2, a)):
                rid = r.headers["cleave-result"]
                assert other.get(f"/v1/results/{rid}/glb").content == r.content
            # a variant set built on one replica is swapped on the other
            build = a.post(f"/v1/meshes/{mid}/variants", json={"pattern": pid, "count": 2})
            assert build.status_code == 202, build.text
            vset = wait_job(b, build.headers["location"])["result"]
            swap = b.post(f"/v1/meshes/{mid}/swap", json={"impact": [0.0, 0.0, 0.7]})
            assert swap.status_code == 200, (swap.text, vset)
    finally:
        one.stop()
        two.stop()


def wait_job(client: httpx.Client, location: str, timeout: float = 120.0) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        job: dict[str, Any] = client.get(location).json()
        if job["status"] in ("succeeded", "failed"):
            assert job["status"] == "succeeded", job
            return job
        time.sleep(0.05)
    raise AssertionError(f"job {location} did not finish in {timeout} s")


def test_cleave_serve_opens_an_s3_store(
    minio: Minio, s3_prefix: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``cleave serve --store s3://...`` with the endpoint and credentials in the
    environment: the app it builds opens the bucket at start-up."""
    s3_env(monkeypatch, minio)
    minio.store(s3_prefix).put("patterns", ID, b"x", {"name": "stored"})
    apps: list[Any] = []
    monkeypatch.setattr("uvicorn.run", lambda app, **kwargs: apps.append(app))
    url = f"s3://{minio.bucket}/{s3_prefix}"
    result = CliRunner().invoke(cli, ["serve", "--store", url, "--no-seed", "--no-warm"])
    assert result.exit_code == 0, result.output
    (app,) = apps
    with TestClient(app, raise_server_exceptions=False) as client:
        assert client.app.state.core.store.exists("patterns", ID)  # type: ignore[attr-defined]
