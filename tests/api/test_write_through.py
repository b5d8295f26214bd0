"""An acknowledged result is stored: the stream's TAIL and the GLB response come after
the result's write, and a failed write reaches the client (a FAIL frame, a 503 problem),
the log and ``/metrics`` instead of a ``Cleave-Result`` ID that later 404s."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest

from cleave.api import frames
from cleave.errors import StoreError
from tests.api.conftest import AppClient, assert_problem

BODY: dict[str, Any] = {"pattern": "uniform-64", "impact": [0.0, 0.0, 0.7]}
GLB = "model/gltf-binary"


def test_tail_and_glb_come_after_the_result_is_stored(make_client: AppClient) -> None:
    client = make_client(seed=True)
    core = client.app.state.core  # type: ignore[attr-defined]
    live = frames.decode_all(client.post("/v1/meshes/sample/fracture", json=BODY).content)
    assert live[-1].kind == "TAIL"
    rid = live[0].meta["result"]
    assert core.store.exists("results", rid)  # already there: no background write pending
    assert all(core.store.exists("fragments", f.meta["id"]) for f in live[1:-1])
    r = client.post("/v1/meshes/sample/fracture", json={**BODY, "seed": 1}, headers={"accept": GLB})
    assert r.status_code == 200 and core.store.exists("results", r.headers["cleave-result"])


def test_a_failed_write_is_a_fail_frame_a_503_and_a_metric(
    make_client: AppClient, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    client = make_client(seed=True)
    core = client.app.state.core  # type: ignore[attr-defined]
    real_put = core.store.put

    def put(kind: str, *args: Any, **kwargs: Any) -> Any:
        if kind == "results":
            raise StoreError("cannot store result: No space left on device")
        return real_put(kind, *args, **kwargs)

    monkeypatch.setattr(core.store, "put", put)
    live = frames.decode_all(client.post("/v1/meshes/sample/fracture", json=BODY).content)
    assert live[-1].kind == "FAIL" and "TAIL" not in [f.kind for f in live]
    assert live[-1].meta["type"] == "urn:cleave:problem:storage-unavailable"
    r = client.post("/v1/meshes/sample/fracture", json={**BODY, "seed": 2}, headers={"accept": GLB})
    assert_problem(r, 503, "storage-unavailable", "No space left")
    assert "storing result" in caplog.text
    metrics = client.get("/metrics").text
    assert "cleave_store_write_failures_total 2.0" in metrics


def test_every_stored_file_is_flushed_before_the_result_lands(
    make_client: AppClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Power-loss durability: each artifact's two files are fsync'd before their rename,
    and its folder after it; the fragments' and meshes' all before the result's renames."""
    client = make_client(seed=True)
    root = client.app.state.core.store.root  # type: ignore[attr-defined]
    events: list[tuple[str, Path]] = []
    real_fsync, real_replace = os.fsync, os.replace

    def fsync(fd: int) -> None:
        events.append(("fsync", Path(os.readlink(f"/proc/self/fd/{fd}"))))
        real_fsync(fd)

    def replace(src: Any, dst: Any) -> None:
        events.append(("flushed before" if ("fsync", Path(src)) in events else "unflushed", dst))
        real_replace(src, dst)

    monkeypatch.setattr(os, "fsync", fsync)
    monkeypatch.setattr(os, "replace", replace)
    live = frames.decode_all(client.post("/v1/meshes/sample/fracture", json=BODY).content)
    assert live[-1].kind == "TAIL"
    fragments, rid = [f.meta["id"] for f in live[1:-1]], live[0].meta["result"]
    renamed = [Path(dst) for what, dst in events if what != "fsync"]
    assert all(what != "unflushed" for what, _ in events)
    for kind, ids in (("fragments", fragments), ("sources", fragments), ("results", [rid])):
        for i in ids:
            assert {f"{i}.bin", f"{i}.json"} <= {p.name for p in renamed if kind in p.parts}
    result_renamed = events.index(("flushed before", root / "results" / rid[-2:] / f"{rid}.bin"))
    flushed_then = {p for what, p in events[:result_renamed] if what == "fsync"}
    for fid in fragments:
        assert {root / "fragments" / fid[-2:], root / "sources" / fid[-2:]} <= flushed_then
    assert ("fsync", root / "results" / rid[-2:]) in events[result_renamed:]
