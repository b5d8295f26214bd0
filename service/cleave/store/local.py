"""The local-directory store backend.

Layout under the root::

    <kind>/<id[-2:]>/<id>.bin     the artifact's bytes
    <kind>/<id[-2:]>/<id>.json    its record: id, kind, size, sha256, meta
    index.jsonl                   append-only journal of puts and deletes

Writes are atomic and durable: each file is written to a temporary name in the same
directory, flushed to disk (``fsync``) and renamed over its final name, and then the
directory is flushed, so an acknowledged write survives a power loss, not only a kill.
The ``.json`` record is renamed last, so an artifact exists exactly when its record does;
a crash leaves at most a stray temporary file, an orphan ``.bin``, or a record whose
``.bin`` rename was lost with the directory's unflushed entries: all removed when the
store is next opened. A ``durable=False`` put (fragments and their meshes, written before
their result) flushes its files on background threads, so the fsyncs of many artifacts
overlap, and its directory entries are flushed before the next durable put of the same
thread writes anything: the result's record lands only after its fragments are durable.
Job states always flush their file; a progress update (``durable=False``) skips the
directory flush, so a power loss may bring back the previous state, never a torn one.

The index is a cache for listings: it is replayed on open, and rebuilt from the records
when it is missing or unreadable (or on :meth:`LocalStore.rebuild_index`). The record's
modification time is the artifact's last read (:meth:`LocalStore.mark_read`).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

from cleave.cache import LRU
from cleave.errors import NotFoundError, StoreError
from cleave.store.base import KINDS, LISTED, Artifact, Kind, Store, check_id, check_job_id
from cleave_geometry.atomic import fsync_dir, write_atomic, write_temp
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
#: Threads flushing ``durable=False`` writes (disk-bound: their fsyncs overlap).
FLUSH_THREADS = 16
#: :meth:`LocalStore.mark_read` moves a record's time only when it is this much older
#: (seconds): a result read all the time is not touched on every read.
READ_GRANULARITY = 60.0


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
        #: ``durable=False`` writes still being flushed -> the write (its folders to flush).
        self._pending: dict[tuple[str, str], Future[set[Path]]] = {}
        #: per thread: its ``durable=False`` writes whose folders are not flushed yet
        self._unsettled = threading.local()
        self._flusher: ThreadPoolExecutor | None = None
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            new = [kind for kind in KINDS if self._make_folder(self.root / kind)]
            if new and self.durable:
                fsync_dir(self.root)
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
        _, record_path = self._paths(kind, id)
        deferred = self.durable and not durable
        with self._lock:
            existing = self._index[kind].get(id)
            found = existing is not None and ((kind, id) in self._pending or record_path.is_file())
        if found and existing is not None:
            if not deferred:
                self._settle()
            return existing
        artifact = Artifact(kind, id, len(data), hashlib.sha256(data).hexdigest(), dict(meta))
        record = canonical_json(_record(artifact), spaced=True)
        if deferred:
            self._defer(artifact, data, record)
        else:
            # This thread's deferred writes become durable while this one's files are
            # flushed, and before they are renamed into place.
            self._write_files(
                artifact, data, record, flush_folders=self.durable, before_rename=self._settle
            )
            self._remember(artifact, len(record))
            self._journal({"op": "put", **_record(_slim(artifact))})
        return artifact

    def get(self, kind: Kind, id: str) -> bytes:
        data_path, _ = self._paths(kind, id)
        self._await_pending(kind, id)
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
        self._await_pending(kind, id)
        with self._lock:
            self.info(kind, id)
            try:
                record_path.unlink(missing_ok=True)  # the record first: gone at once
                data_path.unlink(missing_ok=True)
            except OSError as exc:
                raise StoreError(f"cannot delete {kind[:-1]} {id}: {exc.strerror}") from exc
            self._forget(kind, id)
            self._journal({"op": "delete", "kind": kind, "id": id})

    def rebuild_index(self) -> int:
        """Scan every record, rewrite the journal from them; returns the artifact count."""
        self._await_pending()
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
        """The file is always flushed; the folder too when ``durable`` or when it is the
        job's first state (what the client's ``202`` acknowledges)."""
        path = self._job_path(id)
        try:
            new_folder = self._make_folder(path.parent)
            first = not path.exists()
            self._write_atomic(path, canonical_json(state), flush_folder=False)
            if self.durable and (durable or first):
                fsync_dir(path.parent)
                if new_folder:
                    fsync_dir(self.root)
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

    def mark_read(self, kind: Kind, id: str, when: float | None = None) -> None:
        """Set the record's modification time to ``when`` (now), unless it is less than
        :data:`READ_GRANULARITY` older (one ``stat``); a missing record is ignored."""
        _, record_path = self._paths(kind, id)
        when = time.time() if when is None else when
        with contextlib.suppress(OSError):  # gone meanwhile, or a read-only store
            if when - record_path.stat().st_mtime >= READ_GRANULARITY:
                os.utime(record_path, (when, when))

    def read_times(self, kind: Kind) -> dict[str, float]:
        """Each artifact's record's modification time: its last marked read, else its
        write."""
        if kind not in KINDS:
            raise NotFoundError(f"unknown artifact kind {kind!r}")
        with self._lock:
            ids = list(self._index[kind])
        out: dict[str, float] = {}
        for id in ids:
            with contextlib.suppress(OSError):
                out[id] = self._paths(kind, id)[1].stat().st_mtime
        return out

    # -- internals -----------------------------------------------------------------

    def _job_path(self, id: str) -> Path:
        check_job_id(id)
        return self.root / "jobs" / f"{id}.json"

    def _make_folder(self, folder: Path) -> bool:
        """Create ``folder`` if it is missing; True if it was (its parent needs a flush)."""
        try:
            folder.mkdir()
        except FileExistsError:
            return False
        return True

    def _write_files(
        self,
        artifact: Artifact,
        data: bytes,
        record: bytes,
        *,
        flush_folders: bool,
        before_rename: Callable[[], None] = lambda: None,
    ) -> set[Path]:
        """The artifact's two files, each through a flushed temporary file and a rename
        (the record last; ``before_rename`` runs between); the folders whose entries
        changed, flushed if ``flush_folders`` (else the caller's to flush)."""
        kind, id = artifact.kind, artifact.id
        data_path, record_path = self._paths(kind, id)
        folder = data_path.parent
        temps: list[str] = []
        try:
            changed = {folder, folder.parent} if self._make_folder(folder) else {folder}
            temps.append(_flushed_temp(folder, data, self.durable))
            temps.append(_flushed_temp(folder, record, self.durable))
            before_rename()
            for final in (data_path, record_path):  # the record last
                os.replace(temps[0], final)
                del temps[0]
            if flush_folders:
                for changed_folder in changed:
                    fsync_dir(changed_folder)
        except OSError as exc:
            with contextlib.suppress(OSError):
                if not record_path.exists():
                    data_path.unlink(missing_ok=True)
            raise StoreError(f"cannot store {kind[:-1]} {id}: {exc.strerror or exc}") from exc
        finally:
            for tmp in temps:
                with contextlib.suppress(OSError):
                    os.unlink(tmp)
        return changed

    def _remember(self, artifact: Artifact, record_bytes: int) -> None:
        with self._lock:
            self._index[artifact.kind][artifact.id] = _slim(artifact)
            if artifact.kind not in LISTED:
                self._records.put((artifact.kind, artifact.id), (artifact, record_bytes))

    def _forget(self, kind: Kind, id: str) -> None:
        with self._lock:
            self._index[kind].pop(id, None)
            self._records.pop((kind, id))

    def _defer(self, artifact: Artifact, data: bytes, record: bytes) -> None:
        """Write ``artifact`` on a flusher thread; it is listed and found at once (a
        ``get`` waits for the write), and the folders it changed are flushed by
        :meth:`_settle`."""
        key = (artifact.kind, artifact.id)

        def write() -> set[Path]:
            try:
                folders = self._write_files(artifact, data, record, flush_folders=False)
                self._journal({"op": "put", **_record(_slim(artifact))})
                return folders
            except BaseException:
                self._forget(artifact.kind, artifact.id)
                raise
            finally:
                with self._lock:
                    self._pending.pop(key, None)

        with self._lock:
            if self._flusher is None:
                self._flusher = ThreadPoolExecutor(FLUSH_THREADS, thread_name_prefix="cleave-fsync")
            self._remember(artifact, len(record))
            future = self._flusher.submit(write)
            self._pending[key] = future
        unsettled: list[Future[set[Path]]] = getattr(self._unsettled, "writes", [])
        unsettled.append(future)
        self._unsettled.writes = unsettled

    def _settle(self) -> None:
        """Wait for this thread's deferred writes and flush the folders they changed (in
        parallel); the first failure is raised as the :class:`StoreError` it was."""
        writes: list[Future[set[Path]]] = getattr(self._unsettled, "writes", [])
        if not writes:
            return
        self._unsettled.writes = []
        folders: set[Path] = set()
        failures: list[BaseException] = []
        for future in writes:
            try:
                folders |= future.result()
            except Exception as exc:
                failures.append(exc)
        if failures:
            raise failures[0]
        assert self._flusher is not None  # it ran the writes
        try:
            list(self._flusher.map(fsync_dir, folders))
        except OSError as exc:
            raise StoreError(f"cannot flush the store to disk: {exc.strerror or exc}") from exc

    def _await_pending(self, kind: Kind | None = None, id: str = "") -> None:
        """Wait for the deferred write of ``(kind, id)`` (every one without ``kind``);
        a failed one is gone from the index by then."""
        with self._lock:
            if kind is None:
                futures = list(self._pending.values())
            else:
                one = self._pending.get((kind, id))
                futures = [] if one is None else [one]
        for future in futures:
            with contextlib.suppress(Exception):
                future.result()

    def _write_atomic(
        self, path: Path, data: bytes, durable: bool = True, flush_folder: bool | None = None
    ) -> None:
        # 0600, as the store's files always were; temporary names the store's clean-up
        # recognises (a crash may leave one behind).
        write_atomic(
            path,
            data,
            mode=0o600,
            durable=self.durable and durable,
            tmp_prefix=_TMP_PREFIX,
            flush_folder=flush_folder,
        )

    def _journal(self, entry: dict[str, Any]) -> None:
        try:
            with self._lock, open(self.root / INDEX, "a", encoding="utf-8") as fh:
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
        """Remove temporary files and orphans left by an interrupted write: a ``.bin``
        without its record, or a record without its ``.bin`` (a power loss may keep the
        record's rename and lose the data file's)."""
        for kind in KINDS:
            for path in (self.root / kind).glob("*/*"):
                partner = {".bin": ".json", ".json": ".bin"}.get(path.suffix)
                orphan = partner is not None and not path.with_suffix(partner).exists()
                if path.name.startswith(_TMP_PREFIX) or orphan:
                    with contextlib.suppress(OSError):
                        path.unlink()


def _flushed_temp(folder: Path, data: bytes, flush: bool) -> str:
    """A new temporary file in ``folder`` holding ``data`` (flushed to disk when
    ``flush``); its path."""
    return write_temp(folder, data, flush=flush, prefix=_TMP_PREFIX)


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
