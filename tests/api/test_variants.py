"""Swap variants over HTTP: build as a job, list, swap (= brute force), GLB caching."""

from __future__ import annotations

import math
import time
from typing import Any

import pytest
from fastapi.testclient import TestClient

from cleave.errors import NotFoundError
from tests.api.conftest import AppClient, assert_problem
from tests.conftest import mesh_path


def _wait(client: TestClient, location: str, timeout: float = 240.0) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        job: dict[str, Any] = client.get(location).json()
        if job["status"] in ("succeeded", "failed"):
            return job
        time.sleep(0.1)
    raise AssertionError(f"job {location} did not finish")


def _upload(client: TestClient, name: str) -> str:
    res = client.post(
        "/v1/meshes", content=mesh_path(name).read_bytes(), headers={"content-type": "model/obj"}
    )
    assert res.status_code == 202, res.text
    job = _wait(client, res.headers["location"])
    assert job["status"] == "succeeded", job
    return str(job["result"]["mesh_id"])


def _build(client: TestClient, mesh_id: str, **body: Any) -> dict[str, Any]:
    res = client.post(f"/v1/meshes/{mesh_id}/variants", json=body)
    assert res.status_code == 202, res.text
    assert res.headers["location"].startswith("/v1/jobs/job_")
    return _wait(client, res.headers["location"])


@pytest.fixture(scope="module")
def spot_client(tmp_path_factory: pytest.TempPathFactory) -> Any:
    from cleave.api.app import create_app
    from cleave.api.config import Settings

    store = tmp_path_factory.mktemp("variants") / "store"
    app = create_app(Settings(store=str(store), seed=False, warm=False))
    with TestClient(app, raise_server_exceptions=False) as client:
        mesh_id = _upload(client, "spot.obj")
        job = _build(client, mesh_id, pattern="uniform-64", count=16, seed=3)
        assert job["status"] == "succeeded", job
        yield client, mesh_id, job["result"]["set_id"]


def test_building_16_variants_of_spot_lists_sites_normals_and_ids(spot_client: Any) -> None:
    client, mesh_id, set_id = spot_client
    listing = client.get(f"/v1/meshes/{mesh_id}/variants").json()
    assert listing["current"] == set_id
    (vset,) = listing["sets"]
    assert vset["id"] == set_id and vset["count"] == 16
    assert len({v["id"] for v in vset["variants"]}) == 16
    for v in vset["variants"]:
        assert len(v["site"]) == 3 and len(v["normal"]) == 3
        assert math.isclose(math.hypot(*v["normal"]), 1.0, rel_tol=1e-9)
        assert v["fragments"] > 1


def test_swap_equals_a_brute_force_nearest_site_check(spot_client: Any) -> None:
    client, mesh_id, _ = spot_client
    variants = client.get(f"/v1/meshes/{mesh_id}/variants").json()["sets"][0]["variants"]
    points = [v["site"] for v in variants[:4]]
    points += [[0.1, 0.2, 0.3], [5.0, -5.0, 5.0], [-100.0, 0.0, 3.0], [0.0, 0.0, 0.0]]
    for point in points:
        res = client.post(f"/v1/meshes/{mesh_id}/swap", json={"impact": point})
        assert res.status_code == 200, res.text
        ans = res.json()
        dists = [math.dist(v["site"], point) for v in variants]
        best = min(range(len(dists)), key=lambda i: (dists[i], i))
        assert ans["index"] == best
        assert ans["variant_id"] == variants[best]["id"]
        assert ans["distance"] == pytest.approx(dists[best], abs=1e-12)
        assert ans["href"] == f"/v1/variants/{ans['variant_id']}"


def test_variant_glbs_are_immutable_with_etags_and_304s(spot_client: Any) -> None:
    client, mesh_id, _ = spot_client
    vid = client.post(f"/v1/meshes/{mesh_id}/swap", json={"impact": [0, 0, 0]}).json()["variant_id"]
    res = client.get(f"/v1/variants/{vid}")
    assert res.status_code == 200
    assert res.headers["content-type"] == "model/gltf-binary"
    assert res.content[:4] == b"glTF"
    assert "immutable" in res.headers["cache-control"]
    etag = res.headers["etag"]
    again = client.get(f"/v1/variants/{vid}", headers={"if-none-match": etag})
    assert again.status_code == 304
    assert again.content == b""


def test_swap_and_listing_errors_are_problems(make_client: AppClient, spot_client: Any) -> None:
    client, mesh_id, _ = spot_client
    missing = "mesh_" + "0" * 32
    assert_problem(
        client.post(f"/v1/meshes/{missing}/swap", json={"impact": [0, 0, 0]}),
        404,
        "not-found",
        missing,
    )
    assert_problem(client.get(f"/v1/variants/var_{'1' * 32}"), 404, "not-found")
    res = client.post(f"/v1/meshes/{mesh_id}/swap", json={"impact": [0, "x", 0]})
    assert res.status_code == 422
    res = client.post(
        f"/v1/meshes/{mesh_id}/swap", json={"impact": [0, 0, 0], "set": "vset_" + "2" * 32}
    )
    assert_problem(res, 404, "not-found")
    res = client.post(f"/v1/meshes/{mesh_id}/variants", json={"pattern": "uniform-64", "count": 0})
    assert res.status_code == 422
    res = client.post(
        f"/v1/meshes/{mesh_id}/variants", json={"pattern": "uniform-64", "count": 257}
    )
    assert res.status_code == 422
    fresh = make_client()
    mid = _upload(fresh, "cow.obj")
    assert_problem(fresh.get(f"/v1/meshes/{mid}/variants"), 404, "not-found", "no variant set yet")
    assert_problem(
        fresh.post(f"/v1/meshes/{mid}/swap", json={"impact": [0, 0, 0]}),
        404,
        "not-found",
        "no variant set yet",
    )


def test_building_needs_the_api_key_when_one_is_set(make_client: AppClient) -> None:
    client = make_client(api_key="s3cret")
    res = client.post("/v1/meshes/sample/variants", json={"pattern": "uniform-64", "count": 2})
    assert_problem(res, 401, "unauthorized")


def test_a_set_built_elsewhere_becomes_current_after_the_ttl(
    spot_client: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Replicas share the store: one that cached a mesh's current set picks up a newer set
    another replica built once ``CURRENT_TTL`` has passed, never sooner; the store is
    asked in the background, so the swap that finds the TTL passed answers at once."""
    from cleave.api import variant_sets
    from cleave.api.variant_sets import VariantSets

    client, mesh_id, set_id = spot_client
    other = VariantSets(client.app.state.core)  # another replica's view of the store
    assert other.current_set(mesh_id) == set_id
    job = _build(client, mesh_id, pattern="uniform-64", count=2, seed=9)
    assert job["status"] == "succeeded", job
    newer = job["result"]["set_id"]
    # (the last test of the module: the others expect the first set to be current)
    assert client.get(f"/v1/meshes/{mesh_id}/variants").json()["current"] == newer
    assert other.current_set(mesh_id) == set_id  # still within the TTL
    listed: list[str] = []
    sets = other.sets

    def slow_sets(mid: str) -> Any:
        time.sleep(0.3)  # a slow store (S3): the swap must not wait for it
        listed.append(mid)
        return sets(mid)

    monkeypatch.setattr(other, "sets", slow_sets)
    monkeypatch.setattr(variant_sets, "CURRENT_TTL", 0.0)
    t = time.monotonic()
    assert other.current_set(mesh_id) == set_id  # answered from memory, refreshing
    assert other.current_set(mesh_id) == set_id
    assert time.monotonic() - t < 0.2
    deadline = time.monotonic() + 10
    while other.current_set(mesh_id) != newer:
        assert time.monotonic() < deadline
        time.sleep(0.02)
    assert listed[0] == mesh_id


def test_a_named_set_is_checked_in_the_store_once(spot_client: Any) -> None:
    """A swap naming a set checks in the store that it is a set of that mesh, once (a
    set's record never changes); another mesh's set stays refused."""
    client, mesh_id, set_id = spot_client
    core = client.app.state.core
    from cleave.api.variant_sets import VariantSets

    other = VariantSets(core)
    asked: list[str] = []
    info = core.store.info

    def counted(kind: str, key: str) -> Any:
        asked.append(key)
        return info(kind, key)

    core.store.info = counted
    try:
        assert other.index(mesh_id, set_id)[0] == set_id  # checked, its manifest loaded
        assert set_id in asked
        asked.clear()
        for _ in range(3):
            assert other.index(mesh_id, set_id)[0] == set_id
        with pytest.raises(NotFoundError):
            other.index("msh_" + "0" * 24, set_id)
    finally:
        del core.store.info
    assert asked == []
