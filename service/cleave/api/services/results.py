"""Fracture results: runs, their write-through to the store (a few writer threads), the
writes still pending, and the stored results and fragments (with a replay cache)."""

from __future__ import annotations

import asyncio
import contextlib
import logging
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import TYPE_CHECKING, Any

from cleave.api import backend
from cleave.api.retention import Retention
from cleave.api.services.fracture import Fracture
from cleave.api.services.meshes import Meshes
from cleave.api.services.patterns import Patterns
from cleave.api.workers import WorkPool
from cleave.cache import LRU
from cleave.errors import StoreError
from cleave.store import Artifact, Kind, Store

if TYPE_CHECKING:
    from cleave.engine import FractureRequest

log = logging.getLogger("cleave.api")

#: Threads writing finished results to the store.
STORE_WRITERS = 4


class Results:
    """The results: fractures to run, their stored results and fragments, the writes in
    progress, and the encoded frames of recent results (for fast cached replays)."""

    def __init__(
        self,
        store: Store,
        retention: Retention,
        pool: WorkPool,
        patterns: Patterns,
        meshes: Meshes,
    ) -> None:
        self.store = store
        self.retention = retention
        self.pool = pool
        self.patterns = patterns
        self.meshes = meshes
        #: Encoded FRAG frames of recent results, for fast cached replays (bounded by
        #: entries and by bytes: a few big replays cannot fill RAM).
        self.replays: LRU[str, bytes] = LRU(8, len, 256 << 20)
        #: Results (and their fragments) being written in the background -> the write.
        self.pending: dict[str, Future[Artifact]] = {}
        # Results are written through (the stream's TAIL and the GLB wait for their
        # write), so several writers: one slow disk write does not hold up other requests.
        self._writer = ThreadPoolExecutor(STORE_WRITERS, thread_name_prefix="cleave-store")
        #: called with the exception when a result's write fails (metrics)
        self.on_store_failure: Callable[[BaseException], None] | None = None
        #: called with (seconds, fragments, fallback) when a fracture has run (metrics)
        self.on_fractured: Callable[[float, int, dict[str, str] | None], None] | None = None
        #: called when a request finds its result stored (metrics)
        self.on_cache_hit: Callable[[], None] | None = None
        self._lock = threading.Lock()

    def fracture(self, source: str, pattern_id: str, request: FractureRequest) -> Fracture:
        """One fracture request of ``source`` with ``pattern_id`` (its result ID is known
        at once; nothing runs yet)."""
        return Fracture(self, source, pattern_id, request)

    def run(self, source: str, pattern_id: str, request: FractureRequest) -> backend.Run:
        """A fracture to iterate in a worker (nothing is computed until then)."""
        return backend.Run(self.meshes.source_mesh(source), self.patterns.load(pattern_id), request)

    def fractured(self, seconds: float, fragments: int, fallback: dict[str, str] | None) -> None:
        """Report a fracture that has run (:attr:`on_fractured`)."""
        if self.on_fractured is not None:
            self.on_fractured(seconds, fragments, fallback)

    def cache_hit(self) -> None:
        """Report a request answered from a stored result (:attr:`on_cache_hit`)."""
        if self.on_cache_hit is not None:
            self.on_cache_hit()

    def shutdown(self) -> None:
        """Finish the pending store writes."""
        self._writer.shutdown(wait=True)

    def flush(self, timeout: float = 60.0) -> None:
        """Block until every background store write has finished (benchmarks, tests)."""
        with self._lock:
            futures = list(set(self.pending.values()))
        for future in futures:
            with contextlib.suppress(Exception):
                future.result(timeout=timeout)

    async def settle(self, id: str) -> None:
        """Wait until a result or fragment being written in the background is stored."""
        future = self.pending.get(id)
        if future is not None:
            with contextlib.suppress(Exception):
                await asyncio.wrap_future(future)

    async def settled_info(self, kind: Kind, id: str) -> Artifact:
        """A result's or fragment's metadata once any background write of it is done
        (:class:`NotFoundError` if absent)."""
        await self.settle(id)
        art = self.store.info(kind, id)
        if kind == "results":
            self.retention.read(id)
        return art

    def glb(self, kind: Kind, id: str) -> bytes:
        """A stored result's or fragment's GLB."""
        return self.store.get(kind, id)

    def store_later(self, done: backend.Finished) -> Future[Artifact]:
        """Write a finished result on a store writer; lookups of the result or its
        fragments wait for it (:meth:`settle`), so none ever sees it half-written. The
        fracture routes wait for the future before they acknowledge the result (the
        stream's ``TAIL``, the GLB); a failure is logged, counted and raised as a
        :class:`StoreError`, so the client sees it."""
        rid = done.id
        ids = [rid, *(f.id for f in done.fragments)]

        def write() -> Artifact:
            try:
                return self.store_result(done)
            except Exception as exc:
                log.error("storing result %s failed: %s", rid, exc, exc_info=exc)
                if self.on_store_failure is not None:
                    self.on_store_failure(exc)
                if isinstance(exc, StoreError):
                    raise
                raise StoreError(f"cannot store result {rid}: {exc}") from exc
            finally:
                with self._lock:
                    for key in ids:
                        if self.pending.get(key) is future:
                            del self.pending[key]

        with self._lock:
            future = self._writer.submit(write)
            for key in ids:
                self.pending[key] = future
        return future

    def store_result(self, done: backend.Finished) -> Artifact:
        """Store the fragments, their meshes, then the result (last: a result exists only
        when whole). The fragments and meshes are flushed to disk in the background
        (``durable=False``); the result's own put waits for them before it lands."""
        rid, run = done.id, done.run
        if self.store.exists("results", rid):
            return self.store.info("results", rid)
        for f in done.fragments:
            record = {**f.meta, "result_id": rid}
            self.store.put("fragments", f.id, f.glb, record, durable=False)
        for fid, blob in run.sources():
            self.store.put("sources", fid, blob, {"fragment": fid}, durable=False)
        summary = run.summary()
        meta: dict[str, Any] = {
            "id": rid,
            "source": done.source,
            "pattern_id": done.pattern_id,
            "stored_at": round(time.time(), 3),
            "request": run.request.to_json(),
            "fragments": [f.id for f in done.fragments],
            "engine": {
                k: summary.get(k)
                for k in ("id", "triangles", "volume", "mass", "kernel", "fallback", "collision")
            },
            "timings": {k: round(v, 6) for k, v in done.timings.items()},
        }
        return self.store.put("results", rid, done.glb or run.result_glb(), meta)

    def stored_fragments(self, rid: str) -> list[backend.FragmentOut]:
        """The fragments of a stored result, from the store."""
        out = []
        for fid in self.store.info("results", rid).meta["fragments"]:
            meta = {
                k: v for k, v in self.store.info("fragments", fid).meta.items() if k != "result_id"
            }
            out.append(backend.FragmentOut.make(fid, meta, self.store.get("fragments", fid)))
        return out
