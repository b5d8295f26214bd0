# ruff: noqa: E501  (the catalogue is a table: one request a line)
"""A catalogue of bad input through a real server (uvicorn on a socket): every kind gets a
4xx ``application/problem+json`` answer — never a 5xx, a traceback or a file path — and
the server still answers ``/healthz`` after each.

Two module-scoped servers: an open one (built-ins and the sample mesh seeded, not
warmed) and one with an API key for the authentication cases. Mesh uploads that pass
the request's cheap checks are refused by their job: the job's problem must be a 4xx.
"""

from __future__ import annotations

import io
import json
import re
import socket
import struct
import time
import zipfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import pytest

from cleave.api.config import Settings
from cleave.api.json_limit import MAX_JSON_VALUES
from cleave.api.sample import sample_obj
from cleave.api.schemas import MAX_JSON_BYTES
from tests.live_server import LiveServer, start_server

KEY = "k3y"
JSON = {"content-type": "application/json"}
OBJ = {"content-type": "model/obj"}
GLTF = {"content-type": "model/gltf+json"}
GLB_TYPE = {"content-type": "model/gltf-binary"}
PAT = {"content-type": "application/vnd.cleave.pattern"}
FRACTURE = "/v1/meshes/sample/fracture"
OK = {"pattern": "uniform-64", "impact": [0.0, 0.0, 0.7]}
TETRA = "v {a} {a} {a}\nv {b} {a} {a}\nv {a} {b} {a}\nv {a} {a} {b}\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
LEAKS = re.compile(r'Traceback|File "|site-packages|\.py\b|/work/|/tmp/|/home/|/root/')


@dataclass(frozen=True)
class Case:
    """One bad request: what to send, to which server, and the status(es) expected."""

    name: str
    method: str
    path: str
    status: int | tuple[int, ...] | None = None  # None: any 4xx
    body: bytes | Callable[[httpx.Client], bytes] | None = None
    json_body: Any = None
    headers: dict[str, str | bytes] = field(default_factory=dict)
    server: str = "open"  # or "locked" (API key required)
    job: bool = False  # a 202 is allowed: the job must then fail with a 4xx problem


def fracture(name: str, status: int | tuple[int, ...] | None = 422, **change: Any) -> Case:
    return Case(name, "POST", FRACTURE, status, json_body={**OK, **change})


def raw_json(name: str, text: str | bytes, status: int | tuple[int, ...] | None = None) -> Case:
    data = text.encode() if isinstance(text, str) else text
    return Case(name, "POST", FRACTURE, status, body=data, headers=JSON)


def upload(name: str, data: bytes, headers: dict[str, str], status: Any = None) -> Case:
    return Case(name, "POST", "/v1/meshes", status, body=data, headers=headers, job=True)


def gltf(name: str, doc: Any) -> Case:
    return upload(name, json.dumps(doc).encode(), GLTF)


def glb(json_chunk: bytes, declared: int | None = None) -> bytes:
    chunk = json_chunk + b" " * (-len(json_chunk) % 4)
    length = 20 + len(chunk) if declared is None else declared
    return struct.pack("<4sIIII", b"glTF", 2, length, len(chunk), 0x4E4F534A) + chunk


def zipped(files: dict[str, bytes]) -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as z:
        for name, data in files.items():
            z.writestr(name, data)
    return out.getvalue()


def builtin_pattern(client: httpx.Client) -> bytes:
    pid = client.get("/v1/patterns").json()["patterns"][0]["id"]
    return client.get(f"/v1/patterns/{pid}/file").content


def truncated_pattern(client: httpx.Client) -> bytes:
    data = builtin_pattern(client)
    return data[: len(data) // 2]


def corrupted_pattern(client: httpx.Client) -> bytes:
    data = bytearray(builtin_pattern(client))
    for i in range(64, len(data), 97):
        data[i] ^= 0x5A
    return bytes(data)


def tetra(a: str, b: str) -> bytes:
    return TETRA.format(a=a, b=b).encode()


POINTS_OK = {"kind": "points", "points": [[0, 0, 0], [0.5, 0.5, 0.5]]}
BIG_PLY = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nelement face 99999999\nend_header\n"

CASES: list[Case] = [
    # -- fracture request JSON -----------------------------------------------------------
    raw_json("malformed JSON", "{bad", 400),
    raw_json("empty JSON body", "", (400, 422)),
    raw_json("JSON array body", "[]", 422),
    raw_json("JSON string body", '"x"', 422),
    raw_json("deeply nested arrays", "[" * 100_000, 400),
    raw_json("deeply nested objects", '{"a":' * 100_000, 400),
    raw_json("invalid UTF-8 in JSON", b'{"pattern":"\xff\xfe","impact":[0,0,0]}', (400, 422)),
    raw_json("NaN literal impact", '{"pattern":"uniform-64","impact":[NaN,0,0]}', (400, 422)),
    raw_json("Infinity literal scale", '{"pattern":"uniform-64","impact":[0,0,0],"scale":Infinity}'),
    raw_json("number overflowing to inf", '{"pattern":"uniform-64","impact":[1e400,0,0]}'),
    raw_json("5000-digit number", '{"pattern":"uniform-64","impact":[' + "9" * 5000 + ",0,0]}"),
    Case("missing impact", "POST", FRACTURE, 422, json_body={"pattern": "uniform-64"}),
    fracture("two coordinates", impact=[0, 0]),
    fracture("four coordinates", impact=[0, 0, 0, 0]),
    fracture("boolean coordinates", impact=[True, False, True]),
    fracture("string coordinates", impact=["1", "2", "3"]),
    fracture("null impact", impact=None),
    fracture("object impact", impact={"x": 0}),
    fracture("coordinates of 1e308", impact=[1e308, 0, 0]),
    fracture("scale 1e-9", scale=1e-9),
    fracture("scale 1e300", scale=1e300),
    fracture("scale zero", scale=0),
    fracture("negative scale", scale=-1.0),
    fracture("string scale", scale="2"),
    fracture("boolean scale", scale=True),
    fracture("radius 1e-12", radius=1e-12),
    fracture("radius 1e-8 (below the mesh's minimum)", radius=1e-8),
    fracture("zero direction", direction=[0, 0, 0]),
    fracture("direction underflowing to zero", direction=[1e-200, 1e-200, 0]),
    fracture("boolean direction", direction=[True, 0, 0]),
    fracture("negative seed", seed=-1),
    fracture("seed over 2^53", seed=2**64),
    fracture("fractional seed", seed=1.5),
    fracture("boolean seed", seed=True),
    fracture("unknown member", colour="red"),
    fracture("unknown pattern name", 404, pattern="no-such-pattern"),
    fracture("unknown pattern ID", 404, pattern="pat_" + "0" * 32),
    fracture("numeric pattern", pattern=5),
    fracture("inline pattern of unknown kind", pattern={"kind": "bogus", "cells": 8}),
    fracture("inline pattern with zero cells", pattern={"kind": "uniform", "cells": 0}),
    fracture("inline pattern with 1e9 cells", pattern={"kind": "uniform", "cells": 10**9}),
    fracture("inline pattern with string cells", pattern={"kind": "uniform", "cells": "8"}),
    fracture("inline points out of range", pattern={**POINTS_OK, "points": [[2, 0, 0]]}),
    fracture("hull_vertices 3", options={"hull_vertices": 3}),
    fracture("interior colour out of range", options={"interior_colour": [2, 0, 0]}),
    fracture("boolean interior colour", options={"interior_colour": [True, 0, 0]}),
    fracture("interior texture not base64", options={"interior_texture": "%%%not base64%%%"}),
    fracture("interior texture not an image", options={"interior_texture": "aGVsbG8gd29ybGQ="}),
    fracture("interior name with control characters", options={"interior_name": "a\u0007b"}),
    fracture("unknown kernel", options={"kernel": "fast"}),
    fracture("string speed", options={"speed": "fast"}),
    fracture("falloff 1e-300", options={"falloff": 1e-300}),
    fracture("options not an object", options=[1, 2]),
    Case("fracture as text/plain", "POST", FRACTURE, 415, body=b"{}", headers={"content-type": "text/plain"}),
    Case("fracture without a Content-Type", "POST", FRACTURE, 415, body=b"{}"),
    Case("Accept text/html", "POST", FRACTURE, 406, json_body=OK, headers={"accept": "text/html"}),
    Case("unknown mesh", "POST", "/v1/meshes/mesh_" + "0" * 32 + "/fracture", 404, json_body=OK),
    Case("malformed mesh ID", "POST", "/v1/meshes/..%2F..%2Fetc/fracture", (404, 422), json_body=OK),
    Case("unknown fragment", "POST", "/v1/fragments/frg_" + "0" * 32 + "/fracture", 404, json_body=OK),
    # -- patterns --------------------------------------------------------------------------
    Case("pattern: malformed JSON", "POST", "/v1/patterns", 400, body=b"{", headers=JSON),
    Case("pattern: missing kind", "POST", "/v1/patterns", 422, json_body={"cells": 8}),
    Case("pattern: string cells", "POST", "/v1/patterns", 422, json_body={"kind": "uniform", "cells": "8"}),
    Case("pattern: boolean seed", "POST", "/v1/patterns", 422, json_body={"kind": "uniform", "cells": 8, "seed": True}),
    Case("pattern: over the cell limit", "POST", "/v1/patterns", 422, json_body={"kind": "uniform", "cells": 100_000}),
    Case("pattern: deep nesting", "POST", "/v1/patterns", 400, body=b"[" * 100_000, headers=JSON),
    Case("pattern file: garbage", "POST", "/v1/patterns", 422, body=b"CPAT garbage" * 10, headers=PAT),
    Case("pattern file: truncated", "POST", "/v1/patterns", 422, body=truncated_pattern, headers=PAT),
    Case("pattern file: corrupted", "POST", "/v1/patterns", 422, body=corrupted_pattern, headers=PAT),
    Case("pattern file: empty", "POST", "/v1/patterns", 422, body=b"", headers=PAT),
    Case("pattern as image/png", "POST", "/v1/patterns", 415, body=b"\x89PNG", headers={"content-type": "image/png"}),
    Case("malformed pattern ID", "GET", "/v1/patterns/pat_xyz", (404, 422)),
    Case("unknown pattern", "GET", "/v1/patterns/pat_" + "0" * 32, 404),
    # -- mesh uploads -----------------------------------------------------------------------
    upload("empty mesh", b"", OBJ, 422),
    upload("unsupported media type", b"v 0 0 0", {"content-type": "image/png"}, 415),
    upload("unrecognised bytes", b"\x00\x01\x02garbage" * 20, {"content-type": "application/octet-stream"}, 422),
    upload("OBJ near 1e-200", tetra("0", "1e-200"), OBJ),
    upload("OBJ of 1e308", tetra("0", "1e308"), OBJ),
    upload("OBJ far from the origin", tetra("1e8", "100000000.00001"), OBJ),
    upload("OBJ with NaN", tetra("0", "nan"), OBJ),
    upload("OBJ with inf", tetra("0", "inf"), OBJ),
    upload("OBJ face out of range", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", OBJ),
    upload("flat OBJ", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", OBJ),
    upload("OBJ without faces", b"v 0 0 0\nv 1 0 0\n", OBJ),
    upload("UTF-16 OBJ without faces", "v 0 0 0\n# café\n".encode("utf-16"), OBJ),
    gltf("glTF primitives as a string", {"asset": {"version": "2.0"}, "meshes": [{"primitives": "abc"}]}),
    gltf("glTF meshes of numbers", {"asset": {"version": "2.0"}, "meshes": [1]}),
    gltf("glTF meshes as an object", {"asset": {"version": "2.0"}, "meshes": {"a": 1}}),
    gltf("glTF accessor a number", {"accessors": [1], "meshes": [{"primitives": [{"indices": 0}]}]}),
    gltf("glTF count a string", {"accessors": [{"count": "x"}], "meshes": [{"primitives": [{"indices": 0}]}]}),
    gltf("glTF primitive a number", {"meshes": [{"primitives": [1]}]}),
    gltf("glTF indices a boolean", {"accessors": [{"count": 3}], "meshes": [{"primitives": [{"indices": True}]}]}),
    gltf("glTF document an array", [1, 2, 3]),
    gltf("glTF external buffer", {"asset": {"version": "2.0"}, "buffers": [{"uri": "../../etc/passwd", "byteLength": 9}]}),
    gltf("glTF buffers a string", {"asset": {"version": "2.0"}, "buffers": "x"}),
    upload("glTF deep nesting", b"[" * 100_000, GLTF, 422),
    upload("glTF not UTF-8", b'{"asset": "\xff\xfe"}', GLTF, 422),
    upload("GLB truncated header", b"glTF\x02\x00\x00\x00", GLB_TYPE, 422),
    upload("GLB declaring more bytes", glb(b"{}", declared=10**9), GLB_TYPE, 422),
    upload("GLB JSON deep nesting", glb(b"[" * 50_000), GLB_TYPE, 422),
    upload("GLB JSON wrong types", glb(b'{"meshes": [{"primitives": {"a": 1}}]}'), GLB_TYPE),
    upload("binary STL with a wrong count", b"\x00" * 80 + struct.pack("<I", 10**6) + b"\x00" * 100, {"content-type": "model/stl"}, 422),
    upload("ASCII STL garbage", b"solid x\nfacet normal nonsense\nendsolid\n", {"content-type": "model/stl"}),
    upload("PLY without end_header", b"ply\nformat ascii 1.0\n", {"content-type": "model/ply"}, 422),
    upload("PLY declaring 1e8 faces", BIG_PLY, {"content-type": "model/ply"}, 413),
    upload("zip garbage", b"PK\x03\x04" + b"\x00" * 100, {"content-type": "application/zip"}),
    upload("zip without a mesh", zipped({"readme.txt": b"hello"}), {"content-type": "application/zip"}),
    upload("zip of a zip", zipped({"inner.zip": zipped({"a.obj": sample_obj()})}), {"content-type": "application/zip"}),
    upload("zip with two meshes", zipped({"a.obj": sample_obj(), "b.obj": sample_obj()}), {"content-type": "application/zip"}),
    Case("malformed multipart", "POST", "/v1/meshes", (400, 422), body=b"--x\r\nnonsense", headers={"content-type": "multipart/form-data; boundary=x"}),
    Case("multipart without the file field", "POST", "/v1/meshes", 422, body=b'--x\r\nContent-Disposition: form-data; name="other"\r\n\r\nv 0 0 0\r\n--x--\r\n', headers={"content-type": "multipart/form-data; boundary=x"}),
    Case("unknown ?format=", "POST", "/v1/meshes?format=xyz", 422, body=sample_obj(), headers=OBJ),
    Case("?max_hull_vertices=2", "POST", "/v1/meshes?max_hull_vertices=2", 422, body=sample_obj(), headers=OBJ),
    Case("?name with a slash", "POST", "/v1/meshes?name=a/b", 422, body=sample_obj(), headers=OBJ),
    # -- variants and swap ---------------------------------------------------------------
    Case("variants: count 0", "POST", "/v1/meshes/sample/variants", 422, json_body={"pattern": "uniform-64", "count": 0}),
    Case("variants: count 1e6", "POST", "/v1/meshes/sample/variants", 422, json_body={"pattern": "uniform-64", "count": 10**6}),
    Case("variants: scale 1e-9", "POST", "/v1/meshes/sample/variants", 422, json_body={"pattern": "uniform-64", "count": 2, "scale": 1e-9}),
    Case("variants: string count", "POST", "/v1/meshes/sample/variants", 422, json_body={"pattern": "uniform-64", "count": "2"}),
    Case("swap: malformed JSON", "POST", "/v1/meshes/sample/swap", 400, body=b"{", headers=JSON),
    Case("swap: string impact", "POST", "/v1/meshes/sample/swap", 422, json_body={"impact": ["0", "0", "0"]}),
    Case("swap: malformed set ID", "POST", "/v1/meshes/sample/swap", 422, json_body={"impact": [0, 0, 0], "set": "x"}),
    Case("swap: no variant set yet", "POST", "/v1/meshes/sample/swap", 404, json_body={"impact": [0, 0, 0]}),
    Case("swap: as text/plain", "POST", "/v1/meshes/sample/swap", 415, body=b"{}", headers={"content-type": "text/plain"}),
    # -- routing and HTTP ------------------------------------------------------------------
    Case("PUT on a collection", "PUT", "/v1/meshes", 405),
    Case("DELETE on patterns", "DELETE", "/v1/patterns", 405),
    Case("POST on /healthz", "POST", "/healthz", 405),
    Case("unknown path", "GET", "/v1/nothing-here", 404),
    Case("malformed job ID", "GET", "/v1/jobs/job_x", (404, 422)),
    Case("unknown job", "GET", "/v1/jobs/job_" + "0" * 24, 404),
    Case("unknown result", "GET", "/v1/results/res_" + "0" * 32, 404),
    Case("unknown variant", "GET", "/v1/variants/var_" + "0" * 32, 404),
    # -- the API key (a server that has one) --------------------------------------------
    Case("no key", "POST", "/v1/patterns", 401, json_body={"kind": "uniform", "cells": 8}, server="locked"),
    Case("wrong key", "POST", "/v1/patterns", 401, json_body={"kind": "uniform", "cells": 8}, headers={"x-api-key": "nope"}, server="locked"),
    Case("Basic credentials", "POST", "/v1/patterns", 401, json_body={}, headers={"authorization": "Basic azN5Og=="}, server="locked"),
    Case("a right and a wrong key", "POST", "/v1/patterns", 401, json_body={}, headers={"x-api-key": KEY, "authorization": "Bearer nope"}, server="locked"),
    Case("non-ASCII key", "POST", "/v1/patterns", 401, json_body={}, headers={"x-api-key": "k\u00e9y".encode("latin-1")}, server="locked"),
    Case("malformed JSON without a key", "POST", "/v1/patterns", 401, body=b"{", headers=JSON, server="locked"),
    Case("swap without a key", "POST", "/v1/meshes/sample/swap", 401, json_body={"impact": [0, 0, 0]}, server="locked"),
    Case("fracture without a key", "POST", FRACTURE, 401, json_body=OK, server="locked"),
    Case("delete without a key", "DELETE", "/v1/meshes/mesh_" + "0" * 32, 401, server="locked"),
    Case("upload without a key", "POST", "/v1/meshes", 401, body=sample_obj(), headers=OBJ, server="locked"),
    Case("PUT without a key", "PUT", "/v1/meshes", 401, server="locked"),
]  # fmt: skip


@pytest.fixture(scope="module")
def servers(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, LiveServer]]:
    root = tmp_path_factory.mktemp("bad-inputs")
    open_ = start_server(Settings(store=str(root / "open"), warm=False, workers=2))
    try:
        locked = start_server(
            Settings(store=str(root / "locked"), api_key=KEY, seed=False, warm=False)
        )
    except BaseException:
        open_.stop()
        raise
    yield {"open": open_, "locked": locked}
    open_.stop()
    locked.stop()


@pytest.fixture(scope="module")
def clients(servers: dict[str, LiveServer]) -> Iterator[dict[str, httpx.Client]]:
    made = {name: httpx.Client(base_url=s.url, timeout=30) for name, s in servers.items()}
    yield made
    for client in made.values():
        client.close()


def check_problem(r: httpx.Response, expected: int | tuple[int, ...] | None) -> dict[str, Any]:
    """``r`` is a 4xx problem+json (of the expected status) that leaks nothing."""
    assert r.status_code < 500, r.text
    if expected is None:
        assert 400 <= r.status_code < 500, r.text
    else:
        allowed = (expected,) if isinstance(expected, int) else expected
        assert r.status_code in allowed, r.text
    assert r.headers["content-type"].startswith("application/problem+json"), r.headers
    body: dict[str, Any] = r.json()
    assert body["status"] == r.status_code
    assert body["type"].startswith("urn:cleave:problem:")
    assert isinstance(body["detail"], str) and body["detail"]
    assert not LEAKS.search(r.text), r.text
    return body


def wait_job(client: httpx.Client, location: str, timeout: float = 30.0) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        job: dict[str, Any] = client.get(location).json()
        if job["status"] in ("succeeded", "failed"):
            return job
        time.sleep(0.02)
    raise AssertionError(f"job {location} did not finish in {timeout} s")


def send(client: httpx.Client, case: Case) -> httpx.Response:
    body = case.body(client) if callable(case.body) else case.body
    if case.json_body is not None:
        return client.request(case.method, case.path, json=case.json_body, headers=case.headers)
    return client.request(case.method, case.path, content=body, headers=case.headers)


def test_the_catalogue_is_large() -> None:
    assert len(CASES) >= 60
    assert len({c.name for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_bad_input(case: Case, clients: dict[str, httpx.Client]) -> None:
    client = clients[case.server]
    r = send(client, case)
    if case.job and r.status_code == 202:
        job = wait_job(client, r.headers["location"])
        assert job["status"] == "failed", job
        problem = job["error"]
        assert 400 <= problem["status"] < 500, problem
        assert problem["detail"] and not LEAKS.search(json.dumps(problem)), problem
    else:
        body = check_problem(r, case.status)
        if r.status_code == 405:
            allow = {m.strip() for m in r.headers["allow"].split(",") if m.strip()}
            assert allow and case.method not in allow and "GET" in allow, r.headers
            assert body["detail"].endswith(", ".join(sorted(allow)))
        if r.status_code == 401:
            assert r.headers["www-authenticate"].startswith("Bearer")
    assert client.get("/healthz").json() == {"status": "ok"}


def raw_request(url: str, data: bytes) -> bytes:
    host, port = url.removeprefix("http://").split(":")
    with socket.create_connection((host, int(port)), timeout=10) as sock:
        sock.sendall(data)
        chunks = []
        while chunk := sock.recv(65536):
            chunks.append(chunk)
    return b"".join(chunks)


@pytest.mark.parametrize(
    "request_bytes",
    [
        b"POST /v1/patterns HTTP/1.1\r\nHost: x\r\nContent-Length: abc\r\n\r\n{}",
        b"POST /v1/patterns HTTP/1.1\r\nHost: x\r\nContent-Length: -5\r\n\r\n{}",
        b"POST /v1/patterns HTTP/1.1\r\nHost: x\r\nContent-Length: 2\r\nContent-Length: 3\r\n\r\n{}",
        b"NOT-HTTP\r\n\r\n",
        b"GET /healthz HTTP/1.1\r\nBad Header Line\r\n\r\n",
    ],
    ids=["letters", "negative", "conflicting", "request line", "header line"],
)
def test_unparseable_http_is_a_problem(
    request_bytes: bytes, servers: dict[str, LiveServer], clients: dict[str, httpx.Client]
) -> None:
    answer = raw_request(servers["open"].url, request_bytes)
    head, _, body = answer.partition(b"\r\n\r\n")
    assert head.startswith(b"HTTP/1.1 400 "), answer
    assert b"content-type: application/problem+json" in head.lower(), head
    problem = json.loads(body)
    assert problem["status"] == 400 and problem["type"] == "urn:cleave:problem:bad-request"
    assert clients["open"].get("/healthz").status_code == 200


def test_a_declared_body_over_the_limit_is_refused_unread(
    servers: dict[str, LiveServer], clients: dict[str, httpx.Client]
) -> None:
    request = (
        b"POST /v1/meshes HTTP/1.1\r\nHost: x\r\nContent-Type: model/obj\r\n"
        b"Content-Length: 1000000000000\r\nConnection: close\r\n\r\nv 0 0 0\n"
    )
    answer = raw_request(servers["open"].url, request)
    head, _, body = answer.partition(b"\r\n\r\n")
    assert head.startswith(b"HTTP/1.1 413 "), answer
    assert b"content-type: application/problem+json" in head.lower(), head
    assert json.loads(body)["type"] == "urn:cleave:problem:payload-too-large"
    assert clients["open"].get("/healthz").status_code == 200


def test_a_big_body_without_the_key_is_refused_unread(
    servers: dict[str, LiveServer], clients: dict[str, httpx.Client]
) -> None:
    """50 MB of JSON without the key: a 401 (not a parse error), and the server keeps
    answering other requests meanwhile."""
    started = time.perf_counter()
    r = clients["locked"].post(FRACTURE, content=b"[" * 50_000_000, headers=JSON)
    check_problem(r, 401)
    assert time.perf_counter() - started < 20
    with httpx.Client(base_url=servers["locked"].url, timeout=5) as other:
        assert other.get("/healthz").status_code == 200
    # The key opens the same route (then the body is parsed: here, refused as JSON).
    r = clients["locked"].post(FRACTURE, content=b"{", headers={**JSON, "x-api-key": KEY})
    check_problem(r, 400)
    # With the key, a JSON body over the JSON limit is refused before it is parsed.
    started = time.perf_counter()
    big = b"[" * 50_000_000
    r = clients["locked"].post(FRACTURE, content=big, headers={**JSON, "x-api-key": KEY})
    body = check_problem(r, 413)
    assert body["limit"] == MAX_JSON_BYTES
    assert time.perf_counter() - started < 20


def test_a_json_body_with_too_many_values_is_refused_unparsed(
    clients: dict[str, httpx.Client],
) -> None:
    """Within the byte limit but a million tiny values: refused before parsing."""
    started = time.perf_counter()
    body = b'{"pattern":"uniform-64","impact":[' + b"0," * 1_000_000 + b"0]}"
    r = clients["open"].post(FRACTURE, content=body, headers=JSON)
    problem = check_problem(r, 413)
    assert problem["max_values"] == MAX_JSON_VALUES and "values" in problem["detail"]
    assert time.perf_counter() - started < 10
    # 100,000 inline points (the most a pattern has) are within it: parsed, then validated
    # (refused here for the stray member, so that nothing is generated).
    points = [[0.1, 0.2, 0.3]] * 100_000
    pattern = {"kind": "points", "points": points, "stray": 1}
    r = clients["open"].post(FRACTURE, json={**OK, "pattern": pattern})
    check_problem(r, 422)


def test_a_chunked_json_body_over_the_json_limit_is_refused(
    clients: dict[str, httpx.Client],
) -> None:
    def chunks() -> Iterator[bytes]:
        for _ in range(MAX_JSON_BYTES // 65536 + 2):
            yield b" " * 65536

    r = clients["open"].post(FRACTURE, content=chunks(), headers=JSON)
    check_problem(r, 413)
    assert clients["open"].get("/healthz").status_code == 200


@pytest.mark.parametrize(
    "text",
    [
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n# pierre taillée\nusemtl rôche\n"
        "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
    ],
)
@pytest.mark.parametrize("encoding", ["latin-1", "cp1252", "utf-16", "utf-16-be", "utf-8-sig"])
def test_obj_in_other_encodings_prepares(
    text: str, encoding: str, clients: dict[str, httpx.Client]
) -> None:
    """An OBJ in Latin-1 or UTF-16 is read (no dependency on an encoding detector)."""
    client = clients["open"]
    r = client.post("/v1/meshes", content=text.encode(encoding), headers=OBJ)
    assert r.status_code == 202, r.text
    job = wait_job(client, r.headers["location"])
    assert job["status"] == "succeeded", job
    mesh = client.get(job["result"]["location"]).json()
    assert mesh["triangles"] == 4


def test_a_5xx_keeps_the_connection(
    servers: dict[str, LiveServer], clients: dict[str, httpx.Client], tmp_path: Path
) -> None:
    """A genuine bug stays a 500, with the reference logged: the body names it, and the
    keep-alive connection is not reset."""
    app = servers["open"].app
    patterns = app.state.core.patterns
    original = patterns.info

    def broken(pid: str) -> Any:
        raise RuntimeError("a bug")

    patterns.info = broken
    try:
        client = clients["open"]
        r = client.get("/v1/patterns/pat_" + "1" * 32)
        assert r.status_code == 500
        body = r.json()
        assert body["reference"] in body["detail"] and "a bug" not in r.text
        assert client.get("/healthz").status_code == 200  # same connection, still open
    finally:
        patterns.info = original
