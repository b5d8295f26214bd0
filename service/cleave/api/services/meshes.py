"""Prepared meshes: prepare uploads (as jobs), load them, their aliases, and the size
checks of a fracture's source (a mesh or a stored fragment)."""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from typing import Any

import numpy as np

from cleave.api import backend
from cleave.api.config import Settings
from cleave.api.jobs import Job, JobManager
from cleave.api.sample import SAMPLE_FILENAME, SAMPLE_NAME, sample_obj
from cleave.cache import LRU
from cleave.errors import FractureError
from cleave.parsing import parse_input
from cleave.prep.model import PreparedMesh
from cleave.store import Artifact, Store

#: A pattern scale (or break radius) must be within these multiples of the mesh's size:
#: smaller cells than a millionth of the mesh, or a pattern a million times larger, leave
#: the cut arithmetic (volumes, inertia, plane offsets) without significant digits.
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


class Meshes:
    """The prepared meshes: stored ones, loaded ones (cached, with the meshes of stored
    fragments) and aliases usable in place of an ID (``sample``)."""

    def __init__(
        self,
        settings: Settings,
        store: Store,
        jobs: JobManager,
        job_done: Callable[[Job], None],
    ) -> None:
        self.settings = settings
        self.store = store
        self.jobs = jobs
        self._job_done = job_done
        # bounded by entries and by bytes (a few big meshes cannot fill RAM)
        self.cache: LRU[str, PreparedMesh] = LRU(16, _mesh_bytes, 1 << 30)
        self.aliases: dict[str, str] = {}
        self._lock = threading.Lock()

    def resolve(self, ref: str) -> str:
        """A stored mesh ID for ``ref`` (an ID or the alias ``sample``)."""
        mid = self.aliases.get(ref, ref)
        self.store.info("meshes", mid)
        return mid

    def stored(self) -> list[Artifact]:
        """Every prepared mesh."""
        return self.store.list("meshes")

    def info(self, mid: str) -> Artifact:
        """Metadata of a prepared mesh."""
        return self.store.info("meshes", mid)

    def file(self, mid: str) -> bytes:
        """A prepared mesh's artifact."""
        return self.store.get("meshes", mid)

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

        return self.jobs.submit("prepare-mesh", run, self._job_done)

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
                self.aliases[name] = mid
        return mid

    def seed_sample(self) -> None:
        """Prepare the sample rock into the store (once; same bytes, same ID)."""
        if SAMPLE_NAME in self.aliases:
            return
        self.prepare_now(sample_obj(), filename=SAMPLE_FILENAME, fmt="obj", name=SAMPLE_NAME)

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
            self.cache.put(mid, prepared.mesh)
        return mid

    def load(self, mid: str) -> PreparedMesh:
        """The stored prepared mesh ``mid`` (cached)."""
        hit = self.cache.get(mid)
        if hit is not None:
            return hit
        return self.cache.put(mid, backend.load_prepared(self.store.get("meshes", mid)))

    def delete(self, mid: str) -> None:
        """Remove a prepared mesh (its results stay: they are addressed by content)."""
        self.store.delete("meshes", mid)
        with self._lock:
            for alias, target in list(self.aliases.items()):
                if target == mid:
                    del self.aliases[alias]

    def source_mesh(self, source: str) -> PreparedMesh:
        """The mesh to cut for a source ID: a prepared mesh, or a stored fragment's mesh
        (repeated fracture; the engine then records the fragment as the parent)."""
        if source.startswith("mesh_"):
            return self.load(source)
        hit = self.cache.get(source)
        if hit is None:
            hit = self.cache.put(source, backend.load_prepared(self.store.get("sources", source)))
        return hit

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
