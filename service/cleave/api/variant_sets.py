"""Variant sets in the service: build them as jobs, store them, answer swaps from memory.

Storage (kind ``variants``): each variant's GLB under its ``var_…`` ID, and each set's
manifest (canonical JSON: sites, normals, IDs, fragment counts) under its ``vset_…`` ID
with ``{"type": "set", "mesh_id": …, "created": …}`` metadata. A mesh's *current* set
is the one built last; swaps use it unless a request names another set.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from cleave.api import backend
from cleave.api.core import Core
from cleave.api.jobs import Job
from cleave.errors import NotFoundError
from cleave.store import Artifact
from cleave.variants import VariantIndex, build_variants
from cleave_geometry.canonical import canonical_json

#: How long a replica answers swaps from the current set it last looked up before it
#: asks the store again (the store is shared by every replica). The store is asked in
#: the background: a swap never waits for it, except a mesh's first.
CURRENT_TTL = 2.0

log = logging.getLogger("cleave.api")


class VariantSets:
    """The variant sets of every mesh, with an in-memory index per set."""

    def __init__(self, core: Core) -> None:
        self.core = core
        self._index: dict[str, VariantIndex] = {}
        # mesh ID -> (set ID built last, when the store said so)
        self._current: dict[str, tuple[str, float]] = {}
        # set ID -> its mesh ID, for sets a swap named (a set's record never changes)
        self._owner: dict[str, str] = {}
        self._refreshing: set[str] = set()
        self._refresher = ThreadPoolExecutor(1, thread_name_prefix="cleave-variant-sets")
        self._lock = threading.Lock()

    def start_build(
        self,
        mesh_id: str,
        pattern_id: str,
        count: int,
        seed: int,
        radius: float | None,
        scale: float | None,
        options: dict[str, Any],
    ) -> Job:
        """Queue the build of ``count`` variants of ``mesh_id`` as a job."""
        engine_options = backend.engine_options(options)  # refuse bad options now (422)
        core = self.core

        def run(progress: Callable[[float], None]) -> dict[str, Any]:
            prepared = core.meshes.load(mesh_id)
            pattern = core.patterns.load(pattern_id)
            vset = build_variants(
                prepared, pattern, count, seed, radius, scale, engine_options, progress
            )
            for v in vset.variants:
                meta = {"type": "variant", "set_id": vset.id, "mesh_id": mesh_id, **v.to_json()}
                core.store.put("variants", v.id, v.glb, meta)
            manifest = vset.to_json()
            data = canonical_json(manifest)
            meta = {
                "type": "set",
                "mesh_id": mesh_id,
                "created": time.time(),
                "count": count,
                "pattern_id": pattern_id,
            }
            core.store.put("variants", vset.id, data, meta)
            with self._lock:
                self._index[vset.id] = VariantIndex.from_manifest(manifest)
                self._current[mesh_id] = (vset.id, time.monotonic())
            return {
                "set_id": vset.id,
                "mesh_id": mesh_id,
                "location": f"/v1/meshes/{mesh_id}/variants",
            }

        return core.jobs.submit("build-variants", run, core.job_done)

    def sets(self, mesh_id: str) -> list[Artifact]:
        """The stored sets of ``mesh_id``, oldest first."""
        found = [
            a
            for a in self.core.store.list("variants")
            if a.meta.get("type") == "set" and a.meta.get("mesh_id") == mesh_id
        ]
        return sorted(found, key=lambda a: (a.meta.get("created", 0.0), a.id))

    def manifest(self, set_id: str) -> dict[str, Any]:
        """A stored set's manifest."""
        data: dict[str, Any] = json.loads(self.core.store.get("variants", set_id))
        return data

    def current_set(self, mesh_id: str) -> str:
        """The set swaps use by default: the one built last. The shared store is asked
        for a mesh's first swap, then again in the background once ``CURRENT_TTL`` has
        passed (a set another replica built is used here soon after)."""
        with self._lock:
            known = self._current.get(mesh_id)
        if known is None:
            return self._look_up(mesh_id)
        if time.monotonic() - known[1] >= CURRENT_TTL:
            self._refresh_later(mesh_id)
        return known[0]

    def _look_up(self, mesh_id: str) -> str:
        """Ask the store for the set built last (remembered with the time)."""
        now = time.monotonic()
        sets = self.sets(mesh_id)
        if not sets:
            raise NotFoundError(
                f"mesh {mesh_id} has no variant set yet; build one with "
                f"POST /v1/meshes/{mesh_id}/variants"
            )
        with self._lock:
            held = self._current.get(mesh_id)
            if held is None or held[1] <= now:  # a build here since is newer still
                self._current[mesh_id] = (sets[-1].id, now)
        return sets[-1].id

    def _refresh_later(self, mesh_id: str) -> None:
        """:meth:`_look_up` on the background thread (once at a time per mesh)."""
        with self._lock:
            if mesh_id in self._refreshing:
                return
            self._refreshing.add(mesh_id)

        def refresh() -> None:
            try:
                self._look_up(mesh_id)
            except Exception as exc:  # the cached set stays; the next swap tries again
                log.warning("variant sets of %s: refresh failed: %s", mesh_id, exc)
            finally:
                with self._lock:
                    self._refreshing.discard(mesh_id)

        self._refresher.submit(refresh)

    def index(self, mesh_id: str, set_id: str | None = None) -> tuple[str, VariantIndex]:
        """``(set ID, index)`` for a swap on ``mesh_id`` (``set_id``: that set, checked)."""
        if set_id is None:
            sid = self.current_set(mesh_id)
        else:
            sid = set_id
            with self._lock:
                owner = self._owner.get(sid)
            if owner is None:
                info = self.core.store.info("variants", sid)
                if info.meta.get("type") == "set":
                    owner = str(info.meta.get("mesh_id"))
                    with self._lock:
                        self._owner[sid] = owner
            if owner != mesh_id:
                raise NotFoundError(f"{sid} is not a variant set of mesh {mesh_id}")
        with self._lock:
            hit = self._index.get(sid)
        if hit is not None:
            return sid, hit
        index = VariantIndex.from_manifest(self.manifest(sid))
        with self._lock:
            self._index[sid] = index
        return sid, index
