"""The service core: what the routes call. It owns the store, the work pool, the jobs and
the in-memory caches of loaded artifacts; it knows nothing of HTTP beyond raising
:class:`~cleave.api.errors.ProblemError` for service limits.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import TYPE_CHECKING, Any

import numpy as np

from cleave.api import backend
from cleave.api.config import Settings
from cleave.api.jobs import Job, JobManager
from cleave.api.retention import Retention
from cleave.api.services.patterns import Patterns
from cleave.api.workers import WorkPool
from cleave.cache import LRU
from cleave.errors import (
    FractureError,
    StoreError,
)
from cleave.parsing import parse_input
from cleave.prep.model import PreparedMesh
from cleave.store import Artifact, Kind, Store

if TYPE_CHECKING:
    from cleave.engine import FractureRequest

#: A pattern scale (or break radius) must be within these multiples of the mesh's size:
#: smaller cells than a millionth of the mesh, or a pattern a million times larger, leave
#: the cut arithmetic (volumes, inertia, plane offsets) without significant digits.
log = logging.getLogger("cleave.api")

#: Threads writing finished results to the store.
STORE_WRITERS = 4

MIN_RELATIVE_LENGTH = 1e-6
MAX_RELATIVE_LENGTH = 1e6


def _mesh_bytes(mesh: PreparedMesh) -> int:
    """What a prepared mesh holds in memory, roughly (its surface's arrays and hulls)."""
    s = mesh.surface
    arrays: list[np.ndarray[Any, Any]] = [
        s.positions,
        s.triangles,
        s.corner_normals,
        s.materials,
        s.generated,
    ]
    if s.corner_uvs is not None:
        arrays.append(s.corner_uvs)
    hulls = sum(h.vertices.nbytes + h.triangles.nbytes for h in mesh.hulls)
    return int(sum(a.nbytes for a in arrays) + hulls)


class Core:
    """Shared service state (one per app)."""

    def __init__(self, settings: Settings, store: Store) -> None:
        self.settings = settings
        self.store = store
        self.pool = WorkPool(settings.worker_count, settings.queue_size, settings.retry_after)
        self.jobs = JobManager(self.pool, settings.job_history, store)
        self.retention = Retention(store, settings.retention_days, settings.retention_bytes)
        self.retention.start()
        # bounded by entries and by bytes (a few big meshes or replays cannot fill RAM)
        self.meshes: LRU[str, PreparedMesh] = LRU(16, _mesh_bytes, 1 << 30)
        #: Encoded FRAG frames of recent results, for fast cached replays.
        self.replays: LRU[str, bytes] = LRU(8, len, 256 << 20)
        #: Results (and their fragments) being written in the background -> the write.
        self.pending: dict[str, Future[Artifact]] = {}
        # Results are written through (the stream's TAIL and the GLB wait for their
        # write), so several writers: one slow disk write does not hold up other requests.
        self._writer = ThreadPoolExecutor(STORE_WRITERS, thread_name_prefix="cleave-store")
        self.on_job_done: Callable[[Job], None] | None = None
        #: called with the exception when a result's write fails (metrics)
        self.on_store_failure: Callable[[BaseException], None] | None = None
        self.mesh_aliases: dict[str, str] = {}
        self.warm = False
        self.engine_info: dict[str, Any] = {}
        self._lock = threading.Lock()
        self.patterns = Patterns(settings, store, self.pool)

    def shutdown(self) -> None:
        """Stop the workers; finish pending store writes."""
        self.pool.shutdown()
        self._writer.shutdown(wait=True)
        self.jobs.shutdown()
        self.retention.stop()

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

    def store_later(
        self,
        rid: str,
        source: str,
        pattern_id: str,
        run: backend.Run,
        fragments: list[backend.FragmentOut],
        timings: dict[str, float],
        glb: bytes | None = None,
    ) -> Future[Artifact]:
        """Write a finished result on a store writer; lookups of the result or its
        fragments wait for it (:meth:`settle`), so none ever sees it half-written. The
        fracture routes wait for the future before they acknowledge the result (the
        stream's ``TAIL``, the GLB); a failure is logged, counted and raised as a
        :class:`StoreError`, so the client sees it."""
        ids = [rid, *(f.id for f in fragments)]

        def write() -> Artifact:
            try:
                return self.store_result(rid, source, pattern_id, run, fragments, timings, glb)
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

    # -- meshes --------------------------------------------------------------------

    def resolve_mesh(self, ref: str) -> str:
        """A stored mesh ID for ``ref`` (an ID or the alias ``sample``)."""
        mid = self.mesh_aliases.get(ref, ref)
        self.store.info("meshes", mid)
        return mid

    def start_prepare(
        self,
        data: bytes,
        *,
        filename: str | None,
        fmt: str | None,
        name: str | None,
        max_hull_vertices: int | None = None,
    ) -> Job:
        """Check the upload cheaply (size, format, triangle estimate), then queue the
        preparation as a job (which finishes at once if the mesh is already stored)."""
        s = self.settings
        found = parse_input(
            "mesh file",
            backend.check_upload,
            data,
            filename,
            fmt,
            s.max_body_bytes,
            s.max_triangles,
        )
        params = backend.prepare_params(s.max_body_bytes, s.max_triangles, max_hull_vertices)

        def run(progress: Callable[[float], None]) -> dict[str, Any]:
            mid = self._prepare(data, found, name, params, progress)
            return {"mesh_id": mid, "location": f"/v1/meshes/{mid}"}

        return self.jobs.submit("prepare-mesh", run, self._count_job)

    def prepare_now(
        self, data: bytes, *, filename: str | None, fmt: str | None, name: str | None
    ) -> str:
        """Prepare synchronously (start-up seeding) and make ``name`` an alias usable in
        place of the ID (``sample``); the mesh ID."""
        s = self.settings
        found = backend.check_upload(data, filename, fmt, s.max_body_bytes, s.max_triangles)
        params = backend.prepare_params(s.max_body_bytes, s.max_triangles, None)
        mid = self._prepare(data, found, name, params, lambda _f: None)
        if name:
            with self._lock:
                self.mesh_aliases[name] = mid
        return mid

    def _prepare(
        self,
        data: bytes,
        fmt: str,
        name: str | None,
        params: Any,
        progress: Callable[[float], None],
    ) -> str:
        mid = backend.expected_mesh_id(data, params)
        if not self.store.exists("meshes", mid):
            prepared = backend.prepare(data, fmt, params, progress)
            mid = prepared.id
            meta = backend.mesh_meta(prepared.mesh, len(prepared.data), name)
            self.store.put("meshes", mid, prepared.data, meta)
            self.meshes.put(mid, prepared.mesh)
        return mid

    def _count_job(self, job: Job) -> None:
        if self.on_job_done is not None:
            self.on_job_done(job)

    def load_mesh(self, mid: str) -> PreparedMesh:
        """The stored prepared mesh ``mid`` (cached)."""
        hit = self.meshes.get(mid)
        if hit is not None:
            return hit
        return self.meshes.put(mid, backend.load_prepared(self.store.get("meshes", mid)))

    def delete_mesh(self, mid: str) -> None:
        """Remove a prepared mesh (its results stay: they are addressed by content)."""
        self.store.delete("meshes", mid)
        with self._lock:
            for alias, target in list(self.mesh_aliases.items()):
                if target == mid:
                    del self.mesh_aliases[alias]

    # -- fracture ------------------------------------------------------------------

    def source_size(self, source: str) -> float | None:
        """The size (largest bounding-box side) of a mesh or stored fragment, from its
        stored metadata (``None`` if the metadata does not say)."""
        try:
            if source.startswith("mesh_"):
                lo, hi = np.asarray(self.store.info("meshes", source).meta["bounds"], float)
            else:
                meta = self.store.info("fragments", source).meta
                points = np.concatenate(
                    [np.asarray(h["vertices"], float).reshape(-1, 3) for h in meta["hulls"]]
                )
                lo, hi = points.min(axis=0), points.max(axis=0)
            size = float(np.max(hi - lo))
        except (KeyError, TypeError, ValueError):
            return None
        return size if math.isfinite(size) and size > 0 else None

    def check_lengths(self, source: str, scale: float | None, radius: float | None = None) -> None:
        """Refuse (422, before any work) a pattern scale or break radius the arithmetic
        cannot take for this mesh: a scale outside [MIN, MAX]_RELATIVE_LENGTH times the
        mesh's size, a radius below the minimum."""
        size = self.source_size(source)
        if size is None:
            return
        low, high = MIN_RELATIVE_LENGTH * size, MAX_RELATIVE_LENGTH * size
        for name, value, upper in (("scale", scale, True), ("radius", radius, False)):
            if value is None:
                continue
            if value < low or (upper and value > high):
                bounds = f"{low:.3g}…{high:.3g}" if upper else f"at least {low:.3g}"
                raise FractureError(
                    f"{name} {value:.3g} is out of range for this mesh ({size:.3g} mesh units "
                    f"across): {bounds} ({MIN_RELATIVE_LENGTH:g} to {MAX_RELATIVE_LENGTH:g} "
                    "times its size)"
                    if upper
                    else f"{name} {value:.3g} is too small for this mesh ({size:.3g} mesh "
                    f"units across): {bounds} ({MIN_RELATIVE_LENGTH:g} times its size)"
                )

    def source_mesh(self, source: str) -> PreparedMesh:
        """The mesh to cut for a source ID: a prepared mesh, or a stored fragment's mesh
        (repeated fracture; the engine then records the fragment as the parent)."""
        if source.startswith("mesh_"):
            return self.load_mesh(source)
        hit = self.meshes.get(source)
        if hit is None:
            hit = self.meshes.put(source, backend.load_prepared(self.store.get("sources", source)))
        return hit

    def run(self, source: str, pattern_id: str, request: FractureRequest) -> backend.Run:
        """A fracture to iterate in a worker (nothing is computed until then)."""
        return backend.Run(self.source_mesh(source), self.patterns.load(pattern_id), request)

    def store_result(
        self,
        rid: str,
        source: str,
        pattern_id: str,
        run: backend.Run,
        fragments: list[backend.FragmentOut],
        timings: dict[str, float],
        glb: bytes | None = None,
    ) -> Artifact:
        """Store the fragments, their meshes, then the result (last: a result exists only
        when whole). Fragments can be recomputed, so they skip the flush to disk."""
        if self.store.exists("results", rid):
            return self.store.info("results", rid)
        for f in fragments:
            record = {**f.meta, "result_id": rid}
            self.store.put("fragments", f.id, f.glb, record, durable=False)
        for fid, blob in run.sources():
            self.store.put("sources", fid, blob, {"fragment": fid}, durable=False)
        summary = run.summary()
        meta: dict[str, Any] = {
            "id": rid,
            "source": source,
            "pattern_id": pattern_id,
            "stored_at": round(time.time(), 3),
            "request": run.request.to_json(),
            "fragments": [f.id for f in fragments],
            "engine": {
                k: summary.get(k)
                for k in ("id", "triangles", "volume", "mass", "kernel", "fallback", "collision")
            },
            "timings": {k: round(v, 6) for k, v in timings.items()},
        }
        return self.store.put("results", rid, glb or run.result_glb(), meta)

    def stored_fragments(self, rid: str) -> list[backend.FragmentOut]:
        """The fragments of a stored result, from the store."""
        out = []
        for fid in self.store.info("results", rid).meta["fragments"]:
            meta = {
                k: v for k, v in self.store.info("fragments", fid).meta.items() if k != "result_id"
            }
            out.append(backend.FragmentOut.make(fid, meta, self.store.get("fragments", fid)))
        return out
