"""``POST /v1/meshes/{id}/fracture`` and friends, on the seeded sample mesh and a real mesh."""

from __future__ import annotations

import io
from typing import Any

import pytest
import trimesh
from fastapi.testclient import TestClient

from cleave.api import frames
from tests.api.conftest import AppClient, assert_problem

GLB = "model/gltf-binary"
BODY: dict[str, Any] = {"pattern": "uniform-64", "impact": [0.0, 0.0, 0.7], "seed": 3}


def _frames(r: Any) -> list[frames.Frame]:
    assert r.status_code == 200, r.text
    assert r.headers["content-type"] == frames.MEDIA_TYPE
    return frames.decode_all(r.content)


def test_stream_then_cached_replay(seeded: TestClient) -> None:
    body = {**BODY, "seed": 11}
    live = _frames(seeded.post("/v1/meshes/sample/fracture", json=body))
    kinds = [f.kind for f in live]
    assert kinds[0] == "HEAD" and kinds[-1] == "TAIL" and set(kinds[1:-1]) == {"FRAG"}
    head, tail = live[0].meta, live[-1].meta
    assert head["schema"] == "cleave.fragments" and head["version"] == 1 and head["cells"] == 64
    assert head["cached"] is False and head["fragments"] == len(live) - 2
    assert tail["status"] == "ok" and tail["fragments"] == len(live) - 2
    assert 0 < tail["timings"]["first_fragment"] <= tail["timings"]["last_fragment"]
    for f in live[1:-1]:
        assert f.binary[:4] == b"glTF"
        assert f.meta["id"].startswith("frg_") and f.meta["mass"] > 0
        assert len(f.meta["center_of_mass"]) == 3 and len(f.meta["inertia"]) == 3
    volume = sum(f.meta["volume"] for f in live[1:-1])
    mesh = seeded.get("/v1/meshes/sample").json()
    assert volume == pytest.approx(mesh["volume"], rel=1e-6)
    replay = _frames(seeded.post("/v1/meshes/sample/fracture", json=body))
    assert replay[0].meta["cached"] is True and replay[0].meta["result"] == head["result"]
    assert [(f.meta, f.binary) for f in replay[1:-1]] == [(f.meta, f.binary) for f in live[1:-1]]


def test_glb_result_cached_with_etag(seeded: TestClient) -> None:
    r = seeded.post("/v1/meshes/sample/fracture", json=BODY, headers={"accept": GLB})
    assert r.status_code == 200 and r.headers["content-type"] == GLB
    rid = r.headers["cleave-result"]
    assert r.headers["etag"] == f'"{rid}.glb"'
    assert r.headers["cache-control"] == "public, max-age=31536000, immutable"
    scene = trimesh.load(io.BytesIO(r.content), file_type="glb")
    assert len(scene.geometry) >= 2
    again = seeded.post(
        "/v1/meshes/sample/fracture",
        json=BODY,
        headers={"accept": GLB, "if-none-match": r.headers["etag"]},
    )
    assert again.status_code == 304 and again.content == b""
    down = seeded.get(f"/v1/results/{rid}/glb")
    assert down.content == r.content
    assert (
        seeded.get(
            f"/v1/results/{rid}/glb", headers={"if-none-match": r.headers["etag"]}
        ).status_code
        == 304
    )
    meta = seeded.get(f"/v1/results/{rid}").json()
    assert meta["id"] == rid and meta["request"]["seed"] == 3 and len(meta["fragments"]) >= 2
    # The same request streamed gives the same stored fragments.
    streamed = _frames(seeded.post("/v1/meshes/sample/fracture", json=BODY))
    assert [f.meta["id"] for f in streamed[1:-1]] == meta["fragments"]


def test_compact_glb_by_accept_or_option(seeded: TestClient) -> None:
    """``Accept: model/gltf-binary; compression=meshopt`` and ``options.compact`` give the
    same compact result, with an ID of its own; its fragments' GLBs are compact too."""
    from cleave.engine.output.compact import MESHOPT, read_glb

    standard = seeded.post("/v1/meshes/sample/fracture", json=BODY, headers={"accept": GLB})
    accept = {"accept": f"{GLB}; compression=meshopt"}
    by_accept = seeded.post("/v1/meshes/sample/fracture", json=BODY, headers=accept)
    body = {**BODY, "options": {"compact": True}}
    by_option = seeded.post("/v1/meshes/sample/fracture", json=body, headers={"accept": GLB})
    rid = by_accept.headers["cleave-result"]
    assert rid == by_option.headers["cleave-result"] != standard.headers["cleave-result"]
    assert by_accept.content == by_option.content == seeded.get(f"/v1/results/{rid}/glb").content
    assert MESHOPT in read_glb(by_accept.content)[0]["extensionsRequired"]
    assert len(by_accept.content) < 0.6 * len(standard.content)
    assert seeded.get(f"/v1/results/{rid}").json()["request"]["options"]["compact"] is True
    streamed = _frames(seeded.post("/v1/meshes/sample/fracture", json=body))
    assert all(MESHOPT in read_glb(f.binary)[0]["extensionsRequired"] for f in streamed[1:-1])


def test_deterministic_bytes_across_stores(make_client: AppClient) -> None:
    outs = []
    for _ in range(2):
        c = make_client(seed=True, warm=False)
        outs.append(
            c.post("/v1/meshes/sample/fracture", json=BODY, headers={"accept": GLB}).content
        )
    assert outs[0] == outs[1] and outs[0][:4] == b"glTF"


def test_fragment_fractured_again(seeded: TestClient) -> None:
    live = _frames(seeded.post("/v1/meshes/sample/fracture", json=BODY))
    frag = max(live[1:-1], key=lambda f: f.meta["volume"]).meta
    meta = seeded.get(f"/v1/fragments/{frag['id']}")
    assert meta.status_code == 200 and meta.json()["id"] == frag["id"]
    glb = seeded.get(f"/v1/fragments/{frag['id']}/glb")
    assert glb.status_code == 200 and glb.content[:4] == b"glTF"
    body = {"pattern": "glass", "impact": frag["center_of_mass"], "direction": [0, 0, -1]}
    again = _frames(seeded.post(f"/v1/fragments/{frag['id']}/fracture", json=body))
    children = [f.meta for f in again[1:-1]]
    assert children and all(c["parent_id"] == frag["id"] for c in children)
    assert sum(c["volume"] for c in children) == pytest.approx(frag["volume"], rel=1e-6)


def test_inline_pattern_radius_and_options(seeded: TestClient) -> None:
    body = {
        "pattern": {"kind": "radial", "cells": 30, "sectors": 5},
        "impact": [0.0, 0.0, 0.7],
        "direction": [0.0, 0.0, -1.0],
        "radius": 0.4,
        "options": {"density": 2.0, "hull_vertices": 16},
    }
    got = _frames(seeded.post("/v1/meshes/sample/fracture", json=body))
    frags = [f.meta for f in got[1:-1]]
    assert any(f["remainder"] for f in frags)
    assert all(len(h["vertices"]) <= 16 for f in frags for h in f["hulls"])
    assert sum(f["mass"] for f in frags) == pytest.approx(2.0 * sum(f["volume"] for f in frags))


def test_fracture_errors(seeded: TestClient) -> None:
    path = "/v1/meshes/sample/fracture"
    assert_problem(
        seeded.post("/v1/meshes/mesh_" + "2" * 32 + "/fracture", json=BODY), 404, "not-found"
    )
    assert_problem(
        seeded.post(path, json={**BODY, "pattern": "nope"}), 404, "not-found", "built-in"
    )
    assert_problem(
        seeded.post(path, json={**BODY, "pattern": "pat_" + "3" * 32}), 404, "not-found", "pat_3333"
    )
    body = assert_problem(
        seeded.post(path, json={"pattern": "glass"}), 422, "validation-error", "impact"
    )
    assert body["errors"][0]["location"] == "body.impact"
    assert_problem(
        seeded.post(path, json={**BODY, "radius": -1}), 422, "validation-error", "radius"
    )
    assert_problem(
        seeded.post(path, json={**BODY, "direction": [0, 0, 0]}),
        422,
        "bad-fracture-request",
        "zero",
    )
    assert_problem(
        seeded.post(path, json={**BODY, "options": {"hull_vertices": 300}}), 422, "validation-error"
    )
    # Values that would overflow the engine's arithmetic are outside the service bounds.
    assert_problem(
        seeded.post(path, json={**BODY, "scale": 1e-300}), 422, "validation-error", "scale"
    )
    r = seeded.post(path, json={**BODY, "options": {"falloff": 1e-300, "speed": 1e308}})
    assert_problem(r, 422, "validation-error", "options")
    r = seeded.post(path, json={**BODY, "impact": [1e300, 0, 0]})
    assert_problem(r, 422, "validation-error", "impact")
    r = seeded.post(
        path, content=b'{"pattern": "glass",', headers={"content-type": "application/json"}
    )
    assert_problem(r, 400, "bad-request", "JSON")
    r = seeded.post(path, content=b"pattern=glass", headers={"content-type": "text/plain"})
    assert_problem(r, 415, "unsupported-media-type", "application/json")
    r = seeded.post(path, json=BODY, headers={"accept": "text/html"})
    body = assert_problem(r, 406, "not-acceptable", "text/html")
    assert body["offered"] == [frames.MEDIA_TYPE, GLB]
    assert_problem(
        seeded.post("/v1/fragments/frg_" + "0" * 24 + "/fracture", json=BODY), 404, "not-found"
    )
    assert_problem(seeded.get("/v1/results/res_" + "0" * 32), 404, "not-found")
    assert_problem(seeded.get("/v1/fragments/frg_" + "0" * 24 + "/glb"), 404, "not-found")


def test_failure_after_the_status_line_is_a_fail_frame(
    seeded: TestClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    from cleave.api import backend

    real = backend.fragment_out
    calls = {"n": 0}

    def flaky(fragment: Any, compact: bool = False) -> backend.FragmentOut:
        calls["n"] += 1
        if calls["n"] == 3:
            raise RuntimeError("disk on fire at /secret/path")
        return real(fragment, compact)

    monkeypatch.setattr(backend, "fragment_out", flaky)
    body = {**BODY, "seed": 999}
    got = _frames(seeded.post("/v1/meshes/sample/fracture", json=body))
    assert [f.kind for f in got] == ["HEAD", "FRAG", "FRAG", "FAIL"]
    problem = got[-1].meta
    assert problem["status"] == 500 and problem["type"] == "urn:cleave:problem:internal-error"
    assert "secret" not in problem["detail"] and "reference" in problem["detail"]
    # Nothing half-written: the result was not stored, so the retry computes it afresh.
    monkeypatch.setattr(backend, "fragment_out", real)
    rid = got[0].meta["result"]
    assert_problem(seeded.get(f"/v1/results/{rid}"), 404, "not-found")
    retry = _frames(seeded.post("/v1/meshes/sample/fracture", json=body))
    assert retry[-1].kind == "TAIL" and retry[0].meta["cached"] is False


def test_reads_right_after_a_stream_wait_for_the_background_write(tmp_path: Any) -> None:
    """Fragments and the result are stored after the stream ends; metadata and GLB reads
    of them wait for that write (no 404 in between), however slow the store is."""
    import time

    from cleave.api.app import create_app
    from cleave.api.config import Settings
    from cleave.store import LocalStore

    class SlowStore(LocalStore):
        def put(self, kind: Any, id: str, data: bytes, meta: Any, *, durable: bool = True) -> Any:
            if kind in ("fragments", "results"):
                time.sleep(0.2)
            return super().put(kind, id, data, meta, durable=durable)

    store = SlowStore(str(tmp_path / "store"))
    app = create_app(Settings(store=str(tmp_path / "store"), warm=False), store=store)
    with TestClient(app, raise_server_exceptions=False) as client:
        live = _frames(client.post("/v1/meshes/sample/fracture", json=BODY))
        rid = live[0].meta["result"]
        frags = live[1:-1]
        first = frags[0].meta["id"]
        glb = client.get(f"/v1/fragments/{first}/glb")  # before its metadata: waits too
        assert glb.status_code == 200 and glb.content == frags[0].binary
        for f in frags[1:]:
            meta = client.get(f"/v1/fragments/{f.meta['id']}")
            assert meta.status_code == 200 and meta.json()["id"] == f.meta["id"]
        whole = client.get(f"/v1/results/{rid}/glb")
        assert whole.status_code == 200 and whole.content[:4] == b"glTF"
        assert client.get(f"/v1/results/{rid}").json()["id"] == rid
