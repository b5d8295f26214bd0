"""The local store's index stays small: listed kinds (patterns, meshes, variant sets)
keep their records in memory, the many heavy ones (results, fragments, sources) only
their identity, their records read on demand through a cache bounded in bytes."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from cleave.store.local import INDEX, RECORD_CACHE_BYTES, LocalStore


def _fid(i: int) -> str:
    return "frg_" + hashlib.sha256(str(i).encode()).hexdigest()[:24]


def test_heavy_metadata_stays_on_disk_and_comes_back_whole(tmp_path: Path) -> None:
    store = LocalStore(tmp_path / "s", durable=False)
    hulls = [{"vertices": [[float(i), 0.0, 1.0]] * 64} for i in range(40)]  # ~70 KB of JSON
    for i in range(50):
        store.put("fragments", _fid(i), b"glb", {"n": i, "hulls": hulls})
    store.put("patterns", "pat_" + "a" * 32, b"pat", {"name": "p"})
    journal = (tmp_path / "s" / INDEX).read_text().splitlines()
    assert all("meta" not in json.loads(line) for line in journal[:50])  # identity only
    assert json.loads(journal[50])["meta"] == {"name": "p"}
    assert sum(len(line) for line in journal) < 20_000  # the records are ~3.5 MB
    reopened = LocalStore(tmp_path / "s", durable=False)
    assert reopened.info("fragments", _fid(7)).meta == {"n": 7, "hulls": hulls}
    assert [a.meta["n"] for a in reopened.list("fragments")] == sorted(
        range(50), key=lambda i: _fid(i)
    )
    assert reopened.list("patterns")[0].meta == {"name": "p"}


def test_the_record_cache_is_bounded_in_bytes(tmp_path: Path) -> None:
    store = LocalStore(tmp_path / "s", durable=False)
    big = {"blob": "x" * (RECORD_CACHE_BYTES // 8)}
    for i in range(20):
        store.put("results", "res_" + hashlib.sha256(bytes([i])).hexdigest()[:32], b"r", big)
    assert store._records._weight <= RECORD_CACHE_BYTES
    assert len(store._records) < 20
    ids = [a.id for a in store.list("results")]
    assert all(store.info("results", rid).meta == big for rid in ids)  # read back on demand
