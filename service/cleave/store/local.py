"""The local-directory store backend.

Layout under the root::

    <kind>/<id[-2:]>/<id>.bin     the artifact's bytes
    <kind>/<id[-2:]>/<id>.json    its record: id, kind, size, sha256, meta
    index.jsonl                   append-only journal of puts and deletes

Writes are atomic: each file is written to a temporary name in the same directory,
flushed and renamed over its final name. The ``.json`` record is renamed last, so an
artifact exists exactly when its record does; a crash leaves at most a stray temporary
file or an orphan ``.bin``, both removed when the store is next opened. The index is a
cache for listings: it is replayed on open, and rebuilt from the records when it is
missing or unreadable (or on :meth:`LocalStore.rebuild_index`).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import threading
from pathlib import Path
from typing import Any

from cleave.cache import LRU
from cleave.errors import NotFoundError, StoreError
from cleave.store.base import KINDS, LISTED, Artifact, Kind, Store, check_id, check_job_id
from cleave_geometry.atomic import write_atomic
from cleave_geometry.canonical import canonical_json

INDEX = "index.jsonl"
_TMP_PREFIX = ".tmp-"

# The LISTED kinds keep their whole records in memory. The others (results, fragments,
# sources: many, with heavy metadata such as the fragments' collision shapes) keep only
# their identity in the index and the journal; their records are read when asked for,
# through a cache bounded in bytes.
RECORD_CACHE_ENTRIES = 4096
RECORD_CACHE_BYTES = 64 << 20
#: The metadata of an index entry whose record has not been read (compared by identity).
_UNREAD: dict[str, Any] = {}


class LocalStore(Store):
    """Artifacts as files in a directory (see the module docstring for the layout)."""

    def __init__(self, root: str | os.PathLike[str], *, durable: bool = True) -> None:
        self.root = Path(root).resolve()
        self.durable = durable
        self._lock = threading.RLock()
        self._index: dict[str, dict[str, Artifact]] = {k: {} for k in KINDS}
        self._records: LRU[tuple[str, str], tuple[Artifact, int]] = LRU(
            RECORD_CACHE_ENTRIES, lambda hit: hit[1], RECORD_CACHE_BYTES
        )
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            for kind in KINDS:
                (self.root / kind).mkdir(exist_ok=True)
        except OSError as exc:
            raise StoreError(f"cannot create the store at {self.root}: {exc.strerror}") from exc
        self._clean()
        if not self._replay():
            self.rebuild_index()

    # -- paths ---------------------------------------------------------------------

    def _paths(self, kind: Kind, id: str) -> tuple[Path, Path]:
        check_id(kind, id)
        folder = self.root / kind / id[-2:]
        return folder / f"{id}.bin", folder / f"{id}.json"

    # -- interface -----------------------------------------------------------------

    def put(
        self, kind: Kind, id: str, data: bytes, meta: dict[str, Any], *, durable: bool = True
    ) -> Artifact:
        data_path, record_path = self._paths(kind, id)
        with self._lock:
            existing = self._index[kind].get(id)
            if existing is not None and record_path.is_file():
                return existing
        artifact = Artifact(kind, id, len(data), hashlib.sha256(data).hexdigest(), dict(meta))
        record = canonical_json(_record(artifact), spaced=True)
        try:
            data_path.parent.mkdir(exist_ok=True)
            self._write_atomic(data_path, data, durable)
            self._write_atomic(record_path, record, durable)
        except OSError as exc:
            with contextlib.suppress(OSError):
                if not record_path.exists():
                    data_path.unlink(missing_ok=True)
            raise StoreError(f"cannot store {kind[:-1]} {id}: {exc.strerror or exc}") from exc
        with self._lock:
            self._index[kind][id] = _slim(artifact)
            if kind not in LISTED:
                self._records.put((kind, id), (artifact, len(record)))
            self._journal({"op": "put", **_record(_slim(artifact))})
        return artifact

    def get(self, kind: Kind, id: str) -> bytes:
        data_path, _ = self._paths(kind, id)
        self.info(kind, id)
        try:
            return data_path.read_bytes()
        except FileNotFoundError:
            raise NotFoundError(f"no {kind[:-1]} {id}") from None
        except OSError as exc:
            raise StoreError(f"cannot read {kind[:-1]} {id}: {exc.strerror or exc}") from exc

    def info(self, kind: Kind, id: str) -> Artifact:
        check_id(kind, id)
        with self._lock:
            hit = self._index[kind].get(id)
        if hit is not None and hit.meta is not _UNREAD:
            return hit  # the common case, on every request: no path objects
        cached = self._records.get((kind, id))
        if cached is not None:
            return cached[0]
        _, record_path = self._paths(kind, id)
        # Not read yet, or written by another process sharing the directory.
        read = _read_record_sized(record_path)
        if read is None or read[0].kind != kind or read[0].id != id:
            raise NotFoundError(f"no {kind[:-1]} {id}")
        artifact = read[0]
        with self._lock:
            self._index[kind][id] = _slim(artifact)
        if kind not in LISTED:
            self._records.put((kind, id), read)
        return artifact

    def list(self, kind: Kind) -> list[Artifact]:
        if kind not in KINDS:
            raise NotFoundError(f"unknown artifact kind {kind!r}")
        with self._lock:
            ids = sorted(self._index[kind])
        if kind in LISTED:
            with self._lock:
                return [self._index[kind][k] for k in ids if k in self._index[kind]]
        out = []
        for k in ids:  # records read on demand (these kinds are not listed by the API)
            with contextlib.suppress(NotFoundError):
                out.append(self.info(kind, k))
        return out

    def delete(self, kind: Kind, id: str) -> None:
        data_path, record_path = self._paths(kind, id)
        with self._lock:
            self.info(kind, id)
            try:
                record_path.unlink(missing_ok=True)  # the record first: gone at once
                data_path.unlink(missing_ok=True)
            except OSError as exc:
                raise StoreError(f"cannot delete {kind[:-1]} {id}: {exc.strerror}") from exc
            self._index[kind].pop(id, None)
            self._records.pop((kind, id))
            self._journal({"op": "delete", "kind": kind, "id": id})

    def rebuild_index(self) -> int:
        """Scan every record, rewrite the journal from them; returns the artifact count."""
        with self._lock:
            index: dict[str, dict[str, Artifact]] = {k: {} for k in KINDS}
            for kind in KINDS:
                for record_path in sorted((self.root / kind).glob("*/*.json")):
                    artifact = _read_record(record_path)
                    if artifact is not None and artifact.kind == kind:
                        index[kind][artifact.id] = _slim(artifact)
            self._index = index
            lines = [
                canonical_json({"op": "put", **_record(a)}, spaced=True).decode() + "\n"
                for kind in KINDS
                for a in index[kind].values()
            ]
            try:
                self._write_atomic(self.root / INDEX, "".join(lines).encode())
            except OSError as exc:
                raise StoreError(f"cannot write the store index: {exc.strerror}") from exc
            return sum(len(v) for v in index.values())

    def put_job(self, id: str, state: dict[str, Any], *, durable: bool = True) -> None:
        path = self._job_path(id)
        try:
            path.parent.mkdir(exist_ok=True)
            self._write_atomic(path, canonical_json(state), durable)
        except OSError as exc:
            raise StoreError(f"cannot store job {id}: {exc.strerror or exc}") from exc

    def get_job(self, id: str) -> dict[str, Any] | None:
        try:
            state = json.loads(self._job_path(id).read_bytes())
        except FileNotFoundError:
            return None
        except (OSError, ValueError) as exc:
            raise StoreError(f"cannot read job {id}: {exc}") from exc
        return state if isinstance(state, dict) else None

    # -- internals -----------------------------------------------------------------

    def _job_path(self, id: str) -> Path:
        check_job_id(id)
        return self.root / "jobs" / f"{id}.json"

    def _write_atomic(self, path: Path, data: bytes, durable: bool = True) -> None:
        # 0600, as the store's files always were; temporary names the store's clean-up
        # recognises (a crash may leave one behind).
        write_atomic(
            path, data, mode=0o600, durable=self.durable and durable, tmp_prefix=_TMP_PREFIX
        )

    def _journal(self, entry: dict[str, Any]) -> None:
        try:
            with open(self.root / INDEX, "a", encoding="utf-8") as fh:
                fh.write(canonical_json(entry, spaced=True).decode() + "\n")
        except OSError:
            pass  # the index is a cache: rebuilt from the records when it is next opened

    def _replay(self) -> bool:
        """Load the index from the journal; False if it is missing or unreadable."""
        path = self.root / INDEX
        if not path.is_file():
            return False
        journal = _read_journal(path)
        if journal is None:
            return False
        index, lines = journal
        if not self._agrees_with_disk(index) or not self._load_unread_records(index):
            return False
        self._index = index
        if len(lines) > 2 * sum(len(v) for v in index.values()) + 100:
            self.rebuild_index()  # compact a journal mostly made of superseded lines
        return True

    def _agrees_with_disk(self, index: dict[str, dict[str, Artifact]]) -> bool:
        """True if the journal's index names the records on disk (a crash may lose a line)."""
        for kind in KINDS:
            on_disk = {p.stem for p in (self.root / kind).glob("*/*.json")}
            if on_disk != set(index[kind]):
                return False
        return True

    def _load_unread_records(self, index: dict[str, dict[str, Artifact]]) -> bool:
        """Read into ``index`` the records of the listed kinds whose metadata the journal
        lacks (a journal of an older store may); False if one cannot be read."""
        for kind in LISTED:
            for key, artifact in list(index[kind].items()):
                if artifact.meta is _UNREAD:
                    record = _read_record(self._paths(kind, key)[1])
                    if record is None:
                        return False
                    index[kind][key] = record
        return True

    def _clean(self) -> None:
        """Remove temporary files and orphan data files left by an interrupted write."""
        for kind in KINDS:
            for path in (self.root / kind).glob("*/*"):
                orphan = path.suffix == ".bin" and not path.with_suffix(".json").exists()
                if path.name.startswith(_TMP_PREFIX) or orphan:
                    with contextlib.suppress(OSError):
                        path.unlink()


def _record(a: Artifact) -> dict[str, Any]:
    out = {"kind": a.kind, "id": a.id, "size": a.size, "sha256": a.sha256}
    if a.meta is not _UNREAD:
        out["meta"] = a.meta
    return out


def _slim(a: Artifact) -> Artifact:
    """What the index keeps of ``a``: all of it for listed kinds, else its identity."""
    if a.kind in LISTED or a.meta is _UNREAD:
        return a
    return Artifact(a.kind, a.id, a.size, a.sha256, _UNREAD)


def _read_journal(path: Path) -> tuple[dict[str, dict[str, Artifact]], list[str]] | None:
    """The index the journal at ``path`` records, and its lines; None if it is unreadable."""
    index: dict[str, dict[str, Artifact]] = {k: {} for k in KINDS}
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
        for line in lines:
            entry = json.loads(line)
            kind = entry["kind"]
            if entry["op"] == "put":
                index[kind][entry["id"]] = _artifact(entry)
            elif entry["op"] == "delete":
                index[kind].pop(entry["id"], None)
            else:
                return None
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return index, lines


def _artifact(entry: dict[str, Any]) -> Artifact:
    kind = entry["kind"]
    if kind not in KINDS:
        raise KeyError(kind)
    meta = entry.get("meta", _UNREAD)
    if not isinstance(meta, dict):
        raise TypeError("meta")
    return _slim(Artifact(kind, entry["id"], int(entry["size"]), str(entry["sha256"]), meta))


def _read_record_sized(path: Path) -> tuple[Artifact, int] | None:
    """The record at ``path`` (its whole metadata) and its size in bytes."""
    try:
        raw = path.read_bytes()
        entry = json.loads(raw)
        kind = entry["kind"]
        if kind not in KINDS or not isinstance(entry["meta"], dict):
            return None
        art = Artifact(kind, entry["id"], int(entry["size"]), str(entry["sha256"]), entry["meta"])
        return art, len(raw)
    except FileNotFoundError:
        return None
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _read_record(path: Path) -> Artifact | None:
    read = _read_record_sized(path)
    return None if read is None else read[0]
