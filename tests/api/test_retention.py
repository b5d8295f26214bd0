"""Retention: results (with their fragments and meshes) go by age and by total bytes,
least recently read first; patterns and meshes stay; a removed result comes back the same."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import pytest

from cleave.api import frames
from cleave.store import local as local_store
from tests.api.conftest import AppClient

GLB = {"accept": "model/gltf-binary"}


def _fracture(client: Any, seed: int) -> tuple[str, bytes]:
    body = {"pattern": "uniform-64", "impact": [0.0, 0.0, 0.7], "seed": seed}
    r = client.post("/v1/meshes/sample/fracture", json=body, headers=GLB)
    assert r.status_code == 200, r.text
    return r.headers["cleave-result"], r.content


def test_old_results_go_with_their_fragments_and_come_back_the_same(
    make_client: AppClient,
) -> None:
    client = make_client(seed=True, retention_days=1)
    core = client.app.state.core  # type: ignore[attr-defined]
    rid, glb = _fracture(client, 1)
    fragments = core.store.info("results", rid).meta["fragments"]
    assert core.retention.sweep() == []  # read just now
    assert core.retention.sweep(now=time.time() + 2 * 86400) == [rid]
    assert not core.store.exists("results", rid)
    assert not any(core.store.exists("fragments", f) for f in fragments)
    assert not any(core.store.exists("sources", f) for f in fragments)
    assert core.store.list("patterns") and core.store.list("meshes")  # kept
    assert client.get(f"/v1/results/{rid}").status_code == 404
    again, same = _fracture(client, 1)
    assert (again, same) == (rid, glb)


def test_the_byte_budget_removes_the_least_recently_read(
    make_client: AppClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Reads are recorded to within a minute; these come seconds after the writes.
    monkeypatch.setattr(local_store, "READ_GRANULARITY", 0.0)
    client = make_client(seed=True)
    core = client.app.state.core  # type: ignore[attr-defined]
    ids = [_fracture(client, seed)[0] for seed in (1, 2, 3)]
    core.retention.max_bytes = 1  # everything is over budget: all but none would stay
    sizes = {rid: core.retention._bytes(core.store.info("results", rid)) for rid in ids}
    core.retention.max_bytes = sizes[ids[0]] + sizes[ids[2]]
    client.get(f"/v1/results/{ids[0]}")  # read: now the most recent
    live = frames.decode_all(
        client.post(
            "/v1/meshes/sample/fracture",
            json={"pattern": "uniform-64", "impact": [0.0, 0.0, 0.7], "seed": 3},
        ).content
    )  # a cached replay is a read too
    assert live[0].meta["cached"] is True
    assert core.retention.sweep() == [ids[1]]
    assert [core.store.exists("results", r) for r in ids] == [True, False, True]


def test_a_restarted_service_sweeps_by_the_reads_served_before(
    make_client: AppClient, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setattr(local_store, "READ_GRANULARITY", 0.0)
    store = str(tmp_path / "shared")
    first = make_client(seed=True, store=store, retention_days=30)
    ids = [_fracture(first, seed)[0] for seed in (1, 2)]
    time.sleep(0.05)
    assert first.get(f"/v1/results/{ids[0]}").status_code == 200  # read after both writes
    again = make_client(seed=True, store=store, retention_days=30)  # a new process
    core = again.app.state.core  # type: ignore[attr-defined]
    sizes = [core.retention._bytes(core.store.info("results", rid)) for rid in ids]
    core.retention.max_bytes = max(sizes)  # room for one
    assert core.retention.sweep() == [ids[1]]
