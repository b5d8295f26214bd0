"""Last reads live in the store (local and a real S3): a restart, or a second process on
the same directory or bucket, sees them, so every retention sweep keeps one LRU order."""

from __future__ import annotations

import os
import time
from pathlib import Path

from cleave.api.retention import Retention
from cleave.store import LocalStore, Store
from tests.store.conftest import Opener

IDS = [f"res_{i:032x}" for i in (1, 2, 3)]


def _stored(store: Store) -> None:
    """Three results of 10 bytes each, stored (``stored_at``) an hour ago in ``IDS`` order
    (a local store's records get that time as well)."""
    for i, rid in enumerate(IDS):
        stored_at = time.time() - 3600 + i
        store.put("results", rid, b"x" * 10, {"stored_at": stored_at})
        if isinstance(store, LocalStore):
            os.utime(store.root / "results" / rid[-2:] / f"{rid}.json", (stored_at, stored_at))


def _marked(store: Store, rid: str) -> None:
    """``rid`` marked read, the mark visible in the store (S3 writes it in the background)."""
    before = store.read_times("results").get(rid, 0.0)
    store.mark_read("results", rid)
    deadline = time.monotonic() + 10
    while store.read_times("results").get(rid, 0.0) <= before:
        assert time.monotonic() < deadline, "the read was never recorded"
        time.sleep(0.05)


def test_another_process_and_a_restart_sweep_by_the_same_reads(opener: Opener) -> None:
    one = opener()
    _stored(one)
    time.sleep(1.1)  # the S3 marker's time has a bucket clock of 1 s resolution at worst
    _marked(one, IDS[0])
    two = opener()  # another replica, or this one restarted
    assert max(two.read_times("results"), key=two.read_times("results").get) == IDS[0]
    # A budget for two results: the least recently read (IDS[1], stored before IDS[2]
    # and never read) goes, not IDS[0], which was stored first but read since.
    assert Retention(two, days=0, max_bytes=20).sweep() == [IDS[1]]
    assert [r for r in IDS if opener().exists("results", r)] == [IDS[0], IDS[2]]
    assert IDS[1] not in opener().read_times("results")


def test_a_hot_result_is_not_touched_on_every_read(opener: Opener) -> None:
    store = opener()
    _stored(store)
    _marked(store, IDS[0])
    first = store.read_times("results")[IDS[0]]
    time.sleep(1.1)
    for _ in range(20):
        store.mark_read("results", IDS[0])  # within the granularity: nothing written
    time.sleep(0.5)
    assert store.read_times("results")[IDS[0]] == first
    store.delete("results", IDS[0])  # its read goes with it
    assert IDS[0] not in store.read_times("results")


def test_local_reads_are_the_record_times(tmp_path: Path) -> None:
    store = LocalStore(tmp_path)
    _stored(store)
    record = tmp_path / "results" / IDS[1][-2:] / f"{IDS[1]}.json"
    stored = record.stat().st_mtime
    store.mark_read("results", IDS[1], when=stored + 30)  # within a minute: not recorded
    assert store.read_times("results")[IDS[1]] == stored == record.stat().st_mtime
    store.mark_read("results", IDS[1], when=stored + 90)
    assert LocalStore(tmp_path).read_times("results")[IDS[1]] == stored + 90
    assert record.stat().st_mtime == stored + 90
