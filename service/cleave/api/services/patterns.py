"""Patterns: store, generate, upload and load them; built-in names and the spec index."""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass

from pydantic import BaseModel

import cleave_patterns as cp
from cleave.api.config import Settings
from cleave.api.errors import ProblemError
from cleave.api.schemas import pattern_spec_args
from cleave.api.workers import WorkPool
from cleave.cache import LRU
from cleave.errors import NotFoundError, PatternError, PatternFormatError
from cleave.parsing import parse_input_as
from cleave.store import Artifact, Store
from cleave_geometry.canonical import canonical_json
from cleave_patterns.export import summary
from cleave_patterns.format import pattern_id as _pattern_id


def _pattern_bytes(pattern: cp.Pattern) -> int:
    """What a pattern's cells hold in memory, roughly."""
    c = pattern.cells
    return int(c.vertices.nbytes + c.face_vertices.nbytes + c.face_normals.nbytes + 64 * c.count)


def spec_key(spec: cp.PatternSpec) -> str:
    """A canonical string for a validated spec (same parameters, same key)."""
    return canonical_json(spec.to_json()).decode("ascii")


@dataclass(frozen=True)
class Created:
    """An artifact and whether this request created it."""

    artifact: Artifact
    created: bool


class Patterns:
    """The stored patterns, the loaded ones (cached) and the indexes by name and spec."""

    def __init__(self, settings: Settings, store: Store, pool: WorkPool) -> None:
        self.settings = settings
        self.store = store
        self.pool = pool
        # bounded by entries and by bytes (a few big patterns cannot fill RAM)
        self.cache: LRU[str, cp.Pattern] = LRU(32, _pattern_bytes, 256 << 20)
        self._spec_ids: dict[str, str] = {}
        self._names: dict[str, str] = {}  # built-in pattern name -> ID
        self._lock = threading.Lock()
        for art in store.list("patterns"):
            if "spec_key" in art.meta:
                self._spec_ids[art.meta["spec_key"]] = art.id
            if art.meta.get("name"):
                self._names[art.meta["name"]] = art.id

    def _store(self, pattern: cp.Pattern, data: bytes, name: str | None = None) -> Created:
        pid = _pattern_id(data)
        key = spec_key(pattern.spec)
        existed = self.store.exists("patterns", pid)
        meta = {**summary(pattern, len(data)), "spec_key": key, "name": name}
        art = self.store.put("patterns", pid, data, meta)
        self.cache.put(pid, pattern)
        with self._lock:
            self._spec_ids.setdefault(key, pid)
            if name:
                self._names[name] = pid
        return Created(art, not existed)

    def _known_spec(self, key: str) -> str | None:
        """The stored pattern generated from spec ``key``: as this process remembers it
        (still stored), else as the store lists it (another replica may have made it);
        ``None`` when there is none."""
        with self._lock:
            known = self._spec_ids.get(key)
        if known is not None and self.store.exists("patterns", known):
            return known
        found = next(
            (a.id for a in self.store.list("patterns") if a.meta.get("spec_key") == key), None
        )
        with self._lock:
            if found is None:
                self._spec_ids.pop(key, None)  # deleted (here or on another replica)
            else:
                self._spec_ids[key] = found
        return found

    def create(self, spec: cp.PatternSpec, name: str | None = None) -> Created:
        """Generate (or find) the pattern for ``spec``; run in a worker."""
        known = self._known_spec(spec_key(spec))
        if known is not None:
            return Created(self.store.info("patterns", known), False)
        pattern = cp.generate(spec)
        return self._store(pattern, cp.to_bytes(pattern), name)

    def check_size(self, spec: cp.PatternSpec) -> None:
        """Refuse a generation request over the service's cell limit (before any work)."""
        limit = self.settings.max_pattern_cells
        if spec.cells > limit and self._known_spec(spec_key(spec)) is None:
            raise ProblemError(
                422,
                f"cells ({spec.cells}) is over this service's generation limit of {limit}; "
                "generate the pattern offline (cleave pattern new) and upload the file",
                slug="pattern-too-large",
                title="Pattern over the service limits",
                limit=limit,
            )

    def upload(self, data: bytes) -> Created:
        """Validate and store a pattern file; run in a worker."""
        pattern = parse_input_as(PatternFormatError, "pattern file", cp.from_bytes, data)
        return self._store(pattern, data)

    def stored(self) -> list[Artifact]:
        """Every stored pattern."""
        return self.store.list("patterns")

    def info(self, pid: str) -> Artifact:
        """Metadata of a stored pattern."""
        return self.store.info("patterns", pid)

    def file(self, pid: str) -> bytes:
        """A stored pattern's file (``.cpat``)."""
        return self.store.get("patterns", pid)

    def load(self, pid: str) -> cp.Pattern:
        """The stored pattern ``pid`` (cached)."""
        hit = self.cache.get(pid)
        if hit is not None:
            return hit
        return self.cache.put(pid, cp.from_bytes(self.store.get("patterns", pid)))

    def resolve(self, ref: str) -> str:
        """A pattern ID for ``ref``: an ID, or a built-in name (generated if needed)."""
        if cp.is_pattern_id(ref):
            self.store.info("patterns", ref)
            return ref
        known = self._names.get(ref)
        if known is not None:
            return known
        try:
            entry = cp.builtin(ref)
        except PatternError:
            raise NotFoundError(
                f"no pattern {ref!r}: not a pattern ID (pat_ + 32 hex digits) nor a "
                f"built-in name ({', '.join(b.name for b in cp.BUILTINS)})"
            ) from None
        return self.create(entry.spec, entry.name).artifact.id

    async def id_for(self, ref: str | BaseModel) -> str:
        """The pattern ID for a request's ``pattern`` (ID, name or parameters), generated
        in a worker if needed."""
        if isinstance(ref, str):
            if cp.is_pattern_id(ref) or ref in self._names:
                return self.resolve(ref)
            return await self.pool.run(self.resolve, ref)
        kind, cells, seed, region, extra = pattern_spec_args(ref)
        spec = cp.PatternSpec.create(kind, cells, seed, region, **extra)
        with self._lock:  # on the event loop: memory only (create asks the store)
            known = self._spec_ids.get(spec_key(spec))
        if known is not None:
            return known
        self.check_size(spec)
        created = await self.pool.run(self.create, spec)
        return created.artifact.id

    def load_named(self) -> dict[str, cp.Pattern]:
        """Every stored pattern that has a name (the built-ins), loaded: name -> pattern."""
        loaded: dict[str, cp.Pattern] = {}
        for art in self.store.list("patterns"):
            if art.meta.get("name"):
                loaded[art.meta["name"]] = self.load(art.id)
        return loaded

    def seed_builtins(self, progress: Callable[[float], None] | None = None) -> None:
        """Store every built-in pattern (generated once per process)."""
        for i, entry in enumerate(cp.BUILTINS):
            if entry.name not in self._names:
                pattern = cp.build(entry.name)
                self._store(pattern, cp.to_bytes(pattern), entry.name)
            if progress is not None:
                progress((i + 1) / len(cp.BUILTINS))
