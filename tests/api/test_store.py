"""The local-directory store: immutability, atomic writes, the rebuildable index."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from cleave.errors import NotFoundError, StoreError
from cleave.store import LocalStore, check_id, is_valid_id

ID = "pat_" + "ab" * 16
ID2 = "pat_" + "cd" * 16


def test_put_get_info_list_delete(tmp_path: Path) -> None:
    store = LocalStore(tmp_path)
    art = store.put("patterns", ID, b"hello", {"cells": 3})
    assert art.size == 5 and art.meta == {"cells": 3}
    assert store.get("patterns", ID) == b"hello"
    assert store.info("patterns", ID).sha256 == art.sha256
    assert [a.id for a in store.list("patterns")] == [ID]
    assert store.list("meshes") == []
    store.delete("patterns", ID)
    assert not store.exists("patterns", ID)
    with pytest.raises(NotFoundError):
        store.get("patterns", ID)
    with pytest.raises(NotFoundError):
        store.delete("patterns", ID)


def test_put_is_idempotent_and_immutable(tmp_path: Path) -> None:
    store = LocalStore(tmp_path)
    store.put("patterns", ID, b"first", {"n": 1})
    again = store.put("patterns", ID, b"second", {"n": 2})
    assert again.meta == {"n": 1}
    assert store.get("patterns", ID) == b"first"


@pytest.mark.parametrize(
    "bad",
    [
        "../etc/passwd",
        "pat_../../x",
        "pat_ABCDEF0123456789",
        "pat_",
        "",
        "pat_12/34567890",
        "pat_0123456789abcdef\x00",
        "/abs_0123456789",
        "x" * 300,
    ],
)
def test_ids_cannot_reach_outside(tmp_path: Path, bad: str) -> None:
    store = LocalStore(tmp_path / "s")
    assert not is_valid_id(bad)
    with pytest.raises(NotFoundError):
        check_id("patterns", bad)
    with pytest.raises(NotFoundError):
        store.put("patterns", bad, b"x", {})
    with pytest.raises(NotFoundError):
        store.get("patterns", bad)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s"]


def test_unknown_kind(tmp_path: Path) -> None:
    store = LocalStore(tmp_path)
    with pytest.raises(NotFoundError):
        store.list("nope")  # type: ignore[arg-type]


def test_failed_write_leaves_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    store = LocalStore(tmp_path)
    real = os.replace
    calls = []

    def flaky(src: str, dst: str) -> None:
        calls.append(dst)
        if str(dst).endswith(".json"):
            raise OSError(28, "No space left on device")
        real(src, dst)

    monkeypatch.setattr(os, "replace", flaky)
    with pytest.raises(StoreError, match="No space left"):
        store.put("patterns", ID, b"data", {})
    monkeypatch.setattr(os, "replace", real)
    assert not store.exists("patterns", ID)
    leftovers = [p.name for p in (tmp_path / "patterns").rglob("*") if p.is_file()]
    assert leftovers == []
    # A new store over the same directory sees nothing either.
    assert LocalStore(tmp_path).list("patterns") == []


def test_crash_leftovers_are_cleaned_on_open(tmp_path: Path) -> None:
    store = LocalStore(tmp_path)
    store.put("patterns", ID, b"ok", {})
    folder = tmp_path / "patterns" / ID2[-2:]
    folder.mkdir(exist_ok=True)
    (folder / f"{ID2}.bin").write_bytes(b"orphan: data written, record never renamed")
    (folder / ".tmp-abc").write_bytes(b"half")
    reopened = LocalStore(tmp_path)
    assert [a.id for a in reopened.list("patterns")] == [ID]
    assert not (folder / f"{ID2}.bin").exists()
    assert not (folder / ".tmp-abc").exists()


def test_index_is_rebuilt_from_the_files(tmp_path: Path) -> None:
    store = LocalStore(tmp_path)
    store.put("patterns", ID, b"a", {"k": 1})
    store.put("meshes", "mesh_" + "0" * 32, b"b", {"k": 2})
    store.put("patterns", ID2, b"c", {"k": 3})
    store.delete("patterns", ID2)
    (tmp_path / "index.jsonl").unlink()
    again = LocalStore(tmp_path)
    assert [a.id for a in again.list("patterns")] == [ID]
    assert again.info("meshes", "mesh_" + "0" * 32).meta == {"k": 2}
    (tmp_path / "index.jsonl").write_text("not json\n")
    assert [a.id for a in LocalStore(tmp_path).list("patterns")] == [ID]
    assert again.rebuild_index() == 2


def test_journal_missing_a_line_is_detected(tmp_path: Path) -> None:
    store = LocalStore(tmp_path)
    store.put("patterns", ID, b"a", {})
    store.put("patterns", ID2, b"b", {})
    lines = (tmp_path / "index.jsonl").read_text().splitlines()
    (tmp_path / "index.jsonl").write_text(lines[0] + "\n")
    assert {a.id for a in LocalStore(tmp_path).list("patterns")} == {ID, ID2}


def test_artifact_written_by_another_process_is_found(tmp_path: Path) -> None:
    reader = LocalStore(tmp_path)
    LocalStore(tmp_path).put("patterns", ID, b"elsewhere", {})
    assert reader.get("patterns", ID) == b"elsewhere"


def test_journal_is_compacted_on_open(tmp_path: Path) -> None:
    store = LocalStore(tmp_path)
    for i in range(150):
        pid = f"pat_{i:032x}"
        store.put("patterns", pid, b"x", {})
        store.delete("patterns", pid)
    store.put("patterns", ID, b"kept", {})
    assert len((tmp_path / "index.jsonl").read_text().splitlines()) == 301
    again = LocalStore(tmp_path)
    assert [a.id for a in again.list("patterns")] == [ID]
    assert len((tmp_path / "index.jsonl").read_text().splitlines()) == 1


def test_a_record_without_its_data_is_cleaned_on_open(tmp_path: Path) -> None:
    """A power loss may keep a record's rename and lose its data file's."""
    store = LocalStore(tmp_path)
    store.put("patterns", ID, b"ok", {})
    store.put("patterns", ID2, b"lost", {})
    (tmp_path / "patterns" / ID2[-2:] / f"{ID2}.bin").unlink()
    assert [a.id for a in LocalStore(tmp_path).list("patterns")] == [ID]
    assert not (tmp_path / "patterns" / ID2[-2:] / f"{ID2}.json").exists()


def test_a_failed_deferred_write_fails_the_next_durable_put(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Fragments are flushed in the background; if one cannot be written, the result
    put after them (same thread) fails instead of landing without it."""
    store = LocalStore(tmp_path)
    real = os.replace

    def full(src: str, dst: Path) -> None:
        if "fragments" in Path(dst).parts:
            raise OSError(28, "No space left on device")
        real(src, dst)

    monkeypatch.setattr(os, "replace", full)
    frag = "frg_" + "12" * 8
    store.put("fragments", frag, b"glb", {}, durable=False)
    with pytest.raises(StoreError, match="No space left"):
        store.put("results", "res_" + "34" * 16, b"result", {"fragments": [frag]})
    assert not store.exists("fragments", frag) and not store.exists("results", "res_" + "34" * 16)
    monkeypatch.setattr(os, "replace", real)
    store.put("fragments", frag, b"glb", {}, durable=False)  # a retry writes it
    assert store.get("fragments", frag) == b"glb"


def test_job_states_are_flushed(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every state's file is fsync'd (never torn); the folder too for the first state
    (what the 202 acknowledges) and a durable one, not for progress updates."""
    store = LocalStore(tmp_path)
    synced: list[str] = []
    real = os.fsync

    def fsync(fd: int) -> None:
        synced.append(os.readlink(f"/proc/self/fd/{fd}"))
        real(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    job = "job_" + "ab" * 12
    folder = str(tmp_path / "jobs")
    for durable, folder_flushed in ((False, True), (False, False), (True, True)):
        synced.clear()
        store.put_job(job, {"id": job, "durable": durable}, durable=durable)
        assert sum(p.startswith(folder + "/.tmp-") for p in synced) == 1
        assert (folder in synced) == folder_flushed
