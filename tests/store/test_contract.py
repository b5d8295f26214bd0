"""One contract for every store backend: the local directory and a real S3 (MinIO)."""

from __future__ import annotations

import hashlib
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import pytest

from cleave.errors import NotFoundError
from cleave.store import Store
from tests.store.conftest import Opener

ID = "pat_" + "ab" * 16
ID2 = "pat_" + "cd" * 16
MESH = "msh_" + "ef" * 16


@pytest.fixture
def store(opener: Opener) -> Store:
    return opener()


def test_put_get_info_list_delete(store: Store) -> None:
    art = store.put("patterns", ID, b"hello", {"cells": 3, "params": {"bias": 1.5}})
    assert (art.kind, art.id, art.size) == ("patterns", ID, 5)
    assert art.sha256 == hashlib.sha256(b"hello").hexdigest()
    assert store.get("patterns", ID) == b"hello"
    assert store.info("patterns", ID) == art
    assert store.info("patterns", ID).meta == {"cells": 3, "params": {"bias": 1.5}}
    assert store.exists("patterns", ID)
    assert store.list("patterns") == [art]
    assert store.list("meshes") == []
    store.delete("patterns", ID)
    assert not store.exists("patterns", ID)
    assert store.list("patterns") == []
    with pytest.raises(NotFoundError):
        store.get("patterns", ID)
    with pytest.raises(NotFoundError):
        store.info("patterns", ID)
    with pytest.raises(NotFoundError):
        store.delete("patterns", ID)


def test_put_is_idempotent_and_immutable(store: Store) -> None:
    first = store.put("patterns", ID, b"first", {"n": 1})
    again = store.put("patterns", ID, b"second", {"n": 2})
    assert again == first and again.meta == {"n": 1}
    assert store.get("patterns", ID) == b"first"
    assert len(store.list("patterns")) == 1


def test_list_is_sorted_and_per_kind(store: Store) -> None:
    store.put("patterns", ID2, b"2", {})
    store.put("patterns", ID, b"1", {})
    store.put("meshes", MESH, b"m", {"name": "rock"})
    store.put("meshes", ID, b"same id, other kind", {})
    assert [a.id for a in store.list("patterns")] == [ID, ID2]
    assert [a.id for a in store.list("meshes")] == [MESH, ID]
    assert store.get("meshes", ID) == b"same id, other kind"
    assert store.rebuild_index() == 4


def test_empty_bytes_and_empty_meta(store: Store) -> None:
    art = store.put("fragments", "frg_" + "00" * 8, b"", {}, durable=False)
    assert art.size == 0 and store.get("fragments", art.id) == b""


@pytest.mark.parametrize("bad", ["../etc/passwd", "pat_../../x", "pat_ABCDEF01", "pat_", ""])
def test_malformed_ids_are_not_found(store: Store, bad: str) -> None:
    for call in (
        lambda: store.put("patterns", bad, b"x", {}),
        lambda: store.get("patterns", bad),
        lambda: store.info("patterns", bad),
        lambda: store.delete("patterns", bad),
    ):
        with pytest.raises(NotFoundError):
            call()
    assert not store.exists("patterns", bad)


def test_unknown_ids_and_kinds(store: Store) -> None:
    with pytest.raises(NotFoundError):
        store.get("patterns", ID)
    with pytest.raises(NotFoundError):
        store.list("widgets")  # type: ignore[arg-type]
    with pytest.raises(NotFoundError):
        store.get("widgets", ID)  # type: ignore[arg-type]


def test_a_second_instance_sees_the_same_artifacts(opener: Opener) -> None:
    one, two = opener(), opener()
    art = one.put("meshes", MESH, b"mesh bytes", {"name": "rock"})
    assert two.info("meshes", MESH) == art and two.get("meshes", MESH) == b"mesh bytes"
    assert two.put("meshes", MESH, b"other", {"name": "other"}) == art
    assert opener().list("meshes") == [art]  # a store opened later lists it too


def test_concurrent_puts_of_one_id_keep_one_artifact(opener: Opener) -> None:
    stores = [opener(), opener()]
    barrier = threading.Barrier(12)

    def put(i: int) -> Any:
        barrier.wait()
        return stores[i % 2].put("patterns", ID, b"same bytes", {"writer": i})

    with ThreadPoolExecutor(12) as pool:
        results = list(pool.map(put, range(12)))
    # Content addressing: one ID, one content. Each put returns the artifact it stored or
    # found; the store holds exactly one of them, whole.
    fresh = opener()
    assert fresh.info("patterns", ID) in results
    assert fresh.get("patterns", ID) == b"same bytes"
    assert [a.id for a in fresh.list("patterns")] == [ID]


def test_concurrent_puts_of_many_ids(store: Store) -> None:
    ids = [f"frg_{i:016x}" for i in range(48)]
    with ThreadPoolExecutor(8) as pool:
        list(pool.map(lambda i: store.put("fragments", i, i.encode(), {"i": i}), ids))
    assert [a.id for a in store.list("fragments")] == ids
    assert all(store.get("fragments", i) == i.encode() for i in ids)


def test_large_object(store: Store) -> None:
    data = os.urandom(24 * 1024 * 1024 + 17)
    art = store.put("meshes", MESH, data, {"name": "big"})
    assert art.size == len(data)
    got = store.get("meshes", MESH)
    assert len(got) == len(data) and got == data


def test_job_states_are_replaced_and_shared(opener: Opener) -> None:
    """Job states are the store's only mutable records: the last write wins, a second
    instance reads it, an unknown job is None and a malformed ID is not found."""
    one, two = opener(), opener()
    job = "job_" + "ab" * 12
    assert one.get_job(job) is None
    one.put_job(job, {"id": job, "status": "running", "progress": 0.25}, durable=False)
    one.put_job(job, {"id": job, "status": "succeeded", "progress": 1.0, "result": {"n": 1}})
    assert two.get_job(job) == {
        "id": job,
        "status": "succeeded",
        "progress": 1.0,
        "result": {"n": 1},
    }
    for bad in ("job_../../etc", "mesh_" + "0" * 32, "job_" + "0" * 23):
        with pytest.raises(NotFoundError):
            one.put_job(bad, {})
        with pytest.raises(NotFoundError):
            one.get_job(bad)
