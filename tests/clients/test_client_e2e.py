"""The Python client against a real uvicorn server, with real meshes."""

from __future__ import annotations

import asyncio
import io
import json
import struct
import time
from typing import Any

import pytest
import trimesh

import cleave_patterns as cp
from cleave_client import (
    APIError,
    AsyncClient,
    AuthError,
    BadRequestError,
    Client,
    JobFailedError,
    NotFoundError,
    StreamError,
    TooLargeError,
)
from tests.clients.conftest import LiveServer
from tests.conftest import mesh_path


@pytest.fixture(scope="module")
def bunny(live: LiveServer) -> dict[str, Any]:
    """The Stanford bunny uploaded and prepared through the client (progress reported)."""
    seen: list[float] = []
    with Client(live.url) as client:
        mesh = client.upload_mesh(
            mesh_path("stanford-bunny.obj"), name="bunny", progress=seen.append
        )
    assert seen and seen[-1] == 1.0 and seen == sorted(seen)
    return mesh


def test_health(live: LiveServer) -> None:
    with Client(live.url) as client:
        assert client.health() == {"status": "ok"}
        ready = client.ready()
        assert ready["status"] == "ready" and ready["engine"]["warm_fragments"] > 0


def test_bunny_prepared(bunny: dict[str, Any]) -> None:
    assert bunny["id"].startswith("mesh_") and bunny["name"] == "bunny"
    assert bunny["repairs"], "the bunny's holes are filled and reported"
    assert bunny["diagnosis"]["boundary_loops"] == 5
    assert bunny["volume"] > 0


def test_fracture_streams_fragments_as_they_arrive(live: LiveServer, bunny: dict[str, Any]) -> None:
    lo, hi = bunny["bounds"]
    impact = [(lo[0] + hi[0]) / 2, hi[1], (lo[2] + hi[2]) / 2]
    arrivals: list[float] = []
    with Client(live.url) as client:
        start = time.perf_counter()
        with client.fracture(
            bunny["id"], "uniform-200", impact, direction=[0, -1, 0], seed=5
        ) as stream:
            assert stream.header["cells"] == 200 and stream.header["cached"] is False
            fragments = []
            for fragment in stream:
                arrivals.append(time.perf_counter() - start)
                fragments.append(fragment)
        assert stream.trailer is not None and stream.trailer["status"] == "ok"
        assert len(fragments) == stream.trailer["fragments"] == stream.header["fragments"]
        assert len(fragments) > 20
        assert all(f.glb[:4] == b"glTF" and f.parent_id == bunny["id"] for f in fragments)
        assert all(f.shapes and f.mass > 0 and len(f.inertia_diagonal) == 3 for f in fragments)
        assert sum(f.volume for f in fragments) == pytest.approx(bunny["volume"], rel=1e-6)
        timings = stream.trailer["timings"]
        assert timings["first_fragment"] < timings["last_fragment"]
        # The first fragment reached the client before the server had made the last.
        assert arrivals[0] < timings["last_fragment"]
        _check_the_stored_result(client, stream.result_id, fragments, bunny["id"], impact)
        _check_replay_and_refracture(client, fragments, bunny["id"], impact)


def _check_the_stored_result(
    client: Client, result_id: str | None, fragments: list[Any], mesh: str, impact: list[float]
) -> None:
    """The whole result, as one GLB, is the stored one, node per fragment in order."""
    assert result_id is not None
    glb = client.download_result(result_id)
    trimesh.load(io.BytesIO(glb), file_type="glb")  # loads
    (json_len,) = struct.unpack_from("<I", glb, 12)
    doc = json.loads(glb[20 : 20 + json_len])
    roots = [doc["nodes"][i] for i in doc["scenes"][doc.get("scene", 0)]["nodes"]]
    assert [n["extras"]["id"] for n in roots] == [f.id for f in fragments]
    same = client.fracture_glb(mesh, "uniform-200", impact, direction=[0, -1, 0], seed=5)
    assert same == glb


def _check_replay_and_refracture(
    client: Client, fragments: list[Any], mesh: str, impact: list[float]
) -> None:
    """A cached replay streams the same fragments; the largest fragment fractures again."""
    with client.fracture(mesh, "uniform-200", impact, direction=[0, -1, 0], seed=5) as again:
        replay = list(again)
    assert again.header["cached"] is True
    assert [f.meta for f in replay] == [f.meta for f in fragments]
    big = max(fragments, key=lambda f: f.volume)
    with client.fracture_fragment(
        big.id, "glass", big.meta["center_of_mass"], direction=[0, -1, 0]
    ) as sub:
        children = list(sub)
    assert children and all(ch.parent_id == big.id for ch in children)
    assert client.download_fragment(big.id)[:4] == b"glTF"


def test_patterns_through_the_client(live: LiveServer, tmp_path: Any) -> None:
    with Client(live.url) as client:
        made = client.create_pattern("clustered", 30, seed=4, bias=2.0)
        assert made["id"] == cp.generate(cp.PatternSpec.create("clustered", 30, 4, bias=2.0)).id
        assert client.create_pattern("clustered", 30, seed=4, bias=2.0)["id"] == made["id"]
        path = tmp_path / "p.cpat"
        cp.save(cp.generate(cp.PatternSpec.create("grid", 8, 2)), path)
        uploaded = client.upload_pattern(path)
        assert client.download_pattern(uploaded["id"]) == path.read_bytes()
        names = {p["name"] for p in client.list_patterns()}
        assert {"uniform-200", "glass"} <= names
        with pytest.raises(BadRequestError) as err:
            client.create_pattern("clustered", 30, bias=99)
        assert err.value.status == 422 and "bias" in err.value.detail
        assert err.value.problem["type"] == "urn:cleave:problem:validation-error"


def test_errors_carry_problem_details(live: LiveServer, locked: LiveServer) -> None:
    with Client(live.url) as client:
        with pytest.raises(NotFoundError) as nf:
            client.get_mesh("mesh_" + "0" * 32)
        assert nf.value.status == 404 and nf.value.slug == "not-found"
        with pytest.raises(NotFoundError):
            client.fracture("sample", "no-such-pattern", [0, 0, 0.7])
        with pytest.raises(BadRequestError) as bad:
            client.fracture("sample", "glass", [0, 0, 0.7], direction=[0, 0, 0])
        assert bad.value.slug == "bad-fracture-request" and "zero" in bad.value.detail
        with pytest.raises(JobFailedError) as failed:
            client.upload_mesh(mesh_path("woody.obj"))
        assert failed.value.problem["status"] == 422
    with Client(locked.url) as anonymous:
        with pytest.raises(AuthError) as auth:
            anonymous.create_pattern("uniform", 4)
        assert auth.value.status == 401 and auth.value.headers["www-authenticate"]
        assert anonymous.list_patterns() == []
    with Client(locked.url, api_key="k3y") as keyed:
        assert keyed.create_pattern("uniform", 4)["cells"] == 4


def test_oversize_upload(locked: LiveServer) -> None:
    with Client(locked.url, api_key="k3y") as client:
        huge = b"v 0 0 0\n" * (9 * 1024 * 1024)  # 72 MiB, over the 64 MiB default
        with pytest.raises(TooLargeError) as err:
            client.start_mesh_upload(huge, format="obj")
        assert err.value.status == 413 and "limit" in err.value.detail


def test_failure_mid_stream_raises_stream_error(
    live: LiveServer, monkeypatch: pytest.MonkeyPatch
) -> None:
    from cleave.api import backend

    real = backend.fragment_out
    count = {"n": 0}

    def flaky(fragment: Any, compact: bool = False) -> backend.FragmentOut:
        count["n"] += 1
        if count["n"] == 2:
            raise RuntimeError("kaboom")
        return real(fragment, compact)

    monkeypatch.setattr(backend, "fragment_out", flaky)
    with Client(live.url) as client:
        stream = client.fracture("sample", "uniform-64", [0, 0, 0.7], seed=77)
        got: list[Any] = []

        def consume() -> None:
            for fragment in stream:
                got.append(fragment)

        with pytest.raises(StreamError) as err:
            consume()
        assert len(got) == 1
        assert err.value.problem["status"] == 500 and "kaboom" not in str(err.value)


def test_async_client(live: LiveServer) -> None:
    async def main() -> tuple[int, float, dict[str, Any]]:
        async with AsyncClient(live.url) as client:
            mesh = await client.get_mesh("sample")
            stream = await client.fracture(
                "sample", "impact-200", [0, 0, 0.7], direction=[0, 0, -1]
            )
            volume = 0.0
            count = 0
            async with stream:
                async for fragment in stream:
                    volume += fragment.volume
                    count += 1
            assert stream.trailer is not None
            glb = await client.fracture_glb(
                "sample", "impact-200", [0, 0, 0.7], direction=[0, 0, -1]
            )
            assert glb == await client.download_result(str(stream.result_id))
            with pytest.raises(APIError) as err:
                await client.get_pattern("pat_" + "f" * 32)
            assert err.value.status == 404
            seen: list[float] = []
            spot = await client.upload_mesh(mesh_path("spot.obj"), progress=seen.append)
            assert seen[-1] == 1.0 and spot["diagnosis"]["boundary_edges"] == 0
            return count, volume, mesh

    count, volume, mesh = asyncio.run(main())
    assert count > 10 and volume == pytest.approx(mesh["volume"], rel=1e-6)


def test_concurrent_requests_over_capacity_get_503(tmp_path: Any) -> None:
    from cleave.api.config import Settings
    from cleave_client import OverloadedError
    from tests.live_server import start_server

    server = start_server(
        Settings(store=str(tmp_path / "store"), warm=False, workers=1, queue_size=1, retry_after=3)
    )

    async def one(client: AsyncClient, seed: int) -> str:
        try:
            stream = await client.fracture("sample", "uniform-200", [0, 0, 0.7], seed=seed)
            async with stream:
                async for _ in stream:
                    pass
            return "ok"
        except OverloadedError as exc:
            ok = exc.status == 503 and exc.retry_after == 3.0 and "busy" in exc.detail
            return "busy" if ok else f"wrong problem: {exc.problem}"

    async def main() -> list[str]:
        async with AsyncClient(server.url) as client:
            return await asyncio.gather(*(one(client, s) for s in range(8)))

    try:
        outcomes = asyncio.run(main())
        assert "ok" in outcomes and "busy" in outcomes, outcomes
        with Client(server.url) as client:  # and the service recovers
            assert len(list(client.fracture("sample", "uniform-64", [0, 0, 0.7]))) > 1
    finally:
        server.stop()
