"""Both clients on an in-process transport (httpx.MockTransport): response checks against
the generated models, the frame stream, job polling; no server."""

from __future__ import annotations

import asyncio
import json
import struct
from collections.abc import Callable
from typing import Any

import httpx
import pytest

from cleave_client import (
    AsyncClient,
    CleaveClientError,
    Client,
    NotFoundError,
    StreamError,
)

Handler = Callable[[httpx.Request], httpx.Response]
HEAD = {"schema": "cleave.fragments", "version": 1, "mesh": "mesh_a", "pattern": "pat_b"}
HEAD |= {"result": "res_c", "cells": 2}


def frame(kind: str, meta: dict[str, Any], binary: bytes = b"") -> bytes:
    data = json.dumps(meta).encode()
    return struct.pack("<4sII", kind.encode(), len(data), len(binary)) + data + binary


def fragment(i: int) -> bytes:
    return frame("FRAG", {"id": f"frg_{i}", "parent_id": "mesh_a", "volume": 0.5}, b"glTF%d" % i)


def client(handler: Handler) -> Client:
    return Client("http://cleave.test", transport=httpx.MockTransport(handler))


def async_client(handler: Handler) -> AsyncClient:
    return AsyncClient("http://cleave.test", transport=httpx.MockTransport(handler))


def body(*frames: bytes) -> Handler:
    def handle(request: httpx.Request) -> httpx.Response:
        return httpx.Response(200, content=b"".join(frames))

    return handle


def json_reply(doc: Any, status: int = 200) -> Handler:
    return lambda request: httpx.Response(status, json=doc)


def test_a_response_missing_a_required_key_is_refused() -> None:
    missing = r"not a Ready, it lacks \['engine', 'queued'\]"
    ready = client(json_reply({"status": "ready", "workers": 2}))
    with ready as c, pytest.raises(CleaveClientError, match=missing):
        c.ready()
    with client(json_reply([1, 2])) as c, pytest.raises(CleaveClientError, match="JSON object"):
        c.health()
    with client(json_reply({"status": "ok", "extra": 1})) as c:
        assert c.health() == {"status": "ok", "extra": 1}  # more keys than listed are kept


def test_problem_responses_raise_their_error() -> None:
    problem = {"type": "urn:cleave:problem:not-found", "title": "Not Found", "status": 404}
    unknown = client(json_reply(problem | {"detail": "no mesh"}, 404))
    with unknown as c, pytest.raises(NotFoundError, match="no mesh"):
        c.get_mesh("mesh_x")


def test_sync_and_async_streams_agree() -> None:
    handler = body(frame("HEAD", HEAD), fragment(0), fragment(1), frame("TAIL", {"status": "ok"}))
    with client(handler) as c, c.fracture("mesh_a", "uniform-2", (0, 0, 0)) as stream:
        assert stream.header["cells"] == 2 and stream.result_id == "res_c"
        sync = [(f.id, f.parent_id, f.volume, f.glb) for f in stream]
        assert stream.trailer == {"status": "ok"}

    async def run() -> list[tuple[str, str | None, float, bytes]]:
        async with async_client(handler) as c:
            stream = await c.fracture("mesh_a", "uniform-2", (0, 0, 0))
            assert stream.header["cells"] == 2
            async with stream:
                return [(f.id, f.parent_id, f.volume, f.glb) for f in [x async for x in stream]]

    assert (
        sync
        == asyncio.run(run())
        == [
            ("frg_0", "mesh_a", 0.5, b"glTF0"),
            ("frg_1", "mesh_a", 0.5, b"glTF1"),
        ]
    )


@pytest.mark.parametrize(
    ("frames", "message"),
    [
        ((), "ended before its HEAD frame"),
        ((frame("HEAD", HEAD), fragment(0)), "ended before its TAIL frame"),
        ((frame("HEAD", HEAD), frame("FAIL", {"status": 500, "detail": "boom"})), "boom"),
        ((fragment(0),), "starts with FRAG, not HEAD"),
    ],
)
def test_broken_streams_raise_stream_error(frames: tuple[bytes, ...], message: str) -> None:
    with client(body(*frames)) as c, pytest.raises(StreamError, match=message):
        list(c.fracture("mesh_a", "uniform-2", (0, 0, 0)))

    async def run() -> None:
        async with async_client(body(*frames)) as c:
            async for _ in await c.fracture("mesh_a", "uniform-2", (0, 0, 0)):
                pass

    with pytest.raises(StreamError, match=message):
        asyncio.run(run())


def test_fracture_request_body() -> None:
    seen: list[dict[str, Any]] = []

    def handle(request: httpx.Request) -> httpx.Response:
        seen.append(json.loads(request.content))
        return httpx.Response(200, content=frame("HEAD", HEAD) + frame("TAIL", {"status": "ok"}))

    with client(handle) as c:
        pattern = {"kind": "uniform", "cells": 8}
        list(c.fracture("m", pattern, (1, 2, 3), direction=(0, 0, -1), options={"spin": 0.5}))
    assert seen == [
        {
            "pattern": {"kind": "uniform", "cells": 8},
            "impact": [1.0, 2.0, 3.0],
            "seed": 0,
            "direction": [0.0, 0.0, -1.0],
            "options": {"spin": 0.5},
        }
    ]


def _job(status: str, progress: float, result: dict[str, Any] | None) -> dict[str, Any]:
    return {
        "id": "job_1",
        "kind": "prepare-mesh",
        "status": status,
        "progress": progress,
        "stage": status,
        "created": 0.0,
        "started": None,
        "finished": None,
        "result": result,
        "error": None,
    }


def test_upload_polls_the_job_then_reads_the_mesh() -> None:
    jobs = iter([_job("running", 0.5, None), _job("succeeded", 1.0, {"mesh_id": "mesh_9"})])
    mesh = {"id": "mesh_9", "status": "ready", "bytes": 1, "source": {}, "diagnosis": {}}
    mesh |= {"repairs": [], "decomposition": {}, "volume": 1.0, "bounds": [], "triangles": 4}

    def handle(request: httpx.Request) -> httpx.Response:
        if request.method == "POST":
            return httpx.Response(202, json=_job("queued", 0.0, None))
        if request.url.path == "/v1/jobs/job_1":
            return httpx.Response(200, json=next(jobs))
        assert request.url.path == "/v1/meshes/mesh_9"
        return httpx.Response(200, json=mesh)

    seen: list[float] = []
    with client(handle) as c:
        assert c.upload_mesh(b"v 0 0 0\n", format="obj", progress=seen.append) == mesh
    assert seen == [0.5, 1.0]
    lost = iter([_job("queued", 0.0, None), _job("succeeded", 1.0, {})])
    broken = client(lambda r: httpx.Response(200, json=next(lost)))
    with broken as c, pytest.raises(CleaveClientError, match="without a mesh_id"):
        c.upload_mesh(b"v 0 0 0\n", format="obj")


def test_both_clients_have_the_same_methods() -> None:
    def public(cls: type) -> set[str]:
        return {n for n in vars(cls) if not n.startswith("_")}

    assert public(Client) == {"close" if n == "aclose" else n for n in public(AsyncClient)}


def test_a_fragment_exposes_its_compound_shapes_and_mass_properties() -> None:
    tet = {"vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]}
    tet["triangles"] = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]
    cube_half = {"vertices": [[2, 0, 0], [3, 0, 0], [2, 1, 0], [2, 0, 1]]}
    cube_half["triangles"] = tet["triangles"]
    meta = {"id": "frg_0", "parent_id": "mesh_a", "volume": 0.5, "mass": 2.0, "schema": 2}
    meta |= {"center_of_mass": [1, 2, 3], "inertia_diagonal": [1, 2, 3]}
    meta |= {"inertia_orientation": [0, 0, 0.6, 0.8], "linear_velocity": [0, -1, 0]}
    meta |= {"angular_velocity": [0, 0, 2], "hulls": [tet, cube_half]}
    bad = dict(meta, id="frg_1", hulls=[{"vertices": [[0, 0, 0]], "triangles": [[0, 1, 2]]}])
    tail = frame("TAIL", {"status": "ok", "fragments": 2})
    handler = body(frame("HEAD", HEAD), frame("FRAG", meta), frame("FRAG", bad), tail)
    with client(handler) as c, c.fracture("mesh_a", "uniform-2", (0, 0, 0)) as stream:
        good, broken = list(stream)
    assert good.mass == 2.0 and good.center_of_mass == (1.0, 2.0, 3.0)
    assert good.inertia_diagonal == (1.0, 2.0, 3.0)
    assert good.inertia_orientation == (0.0, 0.0, 0.6, 0.8)
    assert good.linear_velocity == (0.0, -1.0, 0.0) and good.angular_velocity == (0, 0, 2.0)
    assert len(good.shapes) == 2  # any number of convex pieces
    first, second = good.shapes
    assert first.vertices[1] == (1.0, 0.0, 0.0) and isinstance(first.vertices[1][0], float)
    assert first.triangles == ((0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3))
    assert second.vertices[0] == (2.0, 0.0, 0.0)
    with pytest.raises(StreamError, match="names a vertex"):
        broken.shapes  # noqa: B018
