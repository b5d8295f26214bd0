"""The store interface: immutable artifacts addressed by ``(kind, id)``.

An artifact is a byte string (the file: a pattern, a prepared mesh, a GLB) plus a small
JSON metadata object (what listings and ``GET`` metadata show). Both are written once;
writing the same ID again is a no-op (content addressing: same ID, same bytes). Only
``delete`` removes an artifact.

A store also keeps each artifact's last read (``mark_read``/``read_times``), which the
retention sweep orders by: every process sharing the store sees the same times.

Beside the artifacts, a store keeps small *mutable* job states (``put_job``/``get_job``):
the JSON of a preparation or variant job, replaced as the job advances, so that any
replica sharing the store answers ``GET /v1/jobs/{id}`` and a restart does not lose a
job's outcome.
"""

from __future__ import annotations

import re
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, Literal

from cleave.errors import NotFoundError

Kind = Literal["patterns", "meshes", "results", "fragments", "sources", "variants"]
#: ``sources`` holds each fragment's mesh (a prepared-mesh artifact) for repeated fracture.
KINDS: tuple[Kind, ...] = ("patterns", "meshes", "results", "fragments", "sources", "variants")
#: The kinds the API lists with their metadata (few, small records): stores keep all their
#: records in memory; of the others (many, with heavy metadata) only a bounded part.
LISTED: tuple[Kind, ...] = ("patterns", "meshes", "variants")

#: Every ID the store accepts: a short lowercase prefix, ``_``, then hex digits. Nothing
#: else (no ``/``, no ``.``) can reach a file path.
ID_RE = re.compile(r"^[a-z]{1,8}_[0-9a-f]{8,64}$")
#: A job's ID (its state is a mutable record, not an artifact).
JOB_ID_RE = re.compile(r"^job_[0-9a-f]{24}$")


def is_valid_id(value: str) -> bool:
    """True if ``value`` has the shape of a store ID."""
    return bool(ID_RE.fullmatch(value))


def check_job_id(value: str) -> str:
    """``value`` if it is a well-formed job ID; :class:`NotFoundError` if not."""
    if not JOB_ID_RE.fullmatch(value):
        raise NotFoundError(f"{value!r} is not a valid job ID")
    return value


def check_id(kind: str, value: str) -> str:
    """``value`` if it is a well-formed ID of a known kind; :class:`NotFoundError` if not."""
    if kind not in KINDS:
        raise NotFoundError(f"unknown artifact kind {kind!r}")
    if not is_valid_id(value):
        raise NotFoundError(f"{value!r} is not a valid {kind[:-1]} ID")
    return value


@dataclass(frozen=True)
class Artifact:
    """One stored artifact's identity and metadata (not its bytes)."""

    kind: Kind
    id: str
    size: int
    sha256: str
    meta: dict[str, Any] = field(default_factory=dict)


class Store(ABC):
    """Immutable content-addressed storage. Implementations are thread-safe."""

    @abstractmethod
    def put(
        self, kind: Kind, id: str, data: bytes, meta: dict[str, Any], *, durable: bool = True
    ) -> Artifact:
        """Store ``data`` and ``meta`` under ``id`` atomically (all or nothing).

        If ``id`` already exists the stored artifact is kept and returned. A durable put
        (the default) is on disk when it returns, surviving a power loss. ``durable=False``
        (the fragments and meshes written before their result) may return before that:
        such writes are durable before the same thread's next durable put writes, so a
        result is stored only once its fragments are; atomicity is kept either way.
        """

    @abstractmethod
    def get(self, kind: Kind, id: str) -> bytes:
        """The artifact's bytes; :class:`NotFoundError` if absent."""

    @abstractmethod
    def info(self, kind: Kind, id: str) -> Artifact:
        """The artifact's metadata; :class:`NotFoundError` if absent."""

    @abstractmethod
    def list(self, kind: Kind) -> list[Artifact]:
        """Every artifact of ``kind``, sorted by ID."""

    @abstractmethod
    def delete(self, kind: Kind, id: str) -> None:
        """Remove an artifact; :class:`NotFoundError` if absent."""

    @abstractmethod
    def mark_read(self, kind: Kind, id: str, when: float | None = None) -> None:
        """Record that the artifact was read at ``when`` (now), where every process
        sharing the store sees it. Cheap, and coarse: a store may skip a read that lands
        within a minute of the last it recorded, and may write it in the background."""

    @abstractmethod
    def read_times(self, kind: Kind) -> dict[str, float]:
        """The recorded last read (a Unix time) of the artifacts of ``kind``; an artifact
        never marked read may be missing or carry its write time."""

    def exists(self, kind: Kind, id: str) -> bool:
        """True if the artifact is stored."""
        try:
            self.info(kind, id)
        except NotFoundError:
            return False
        return True

    def rebuild_index(self) -> int:
        """Rebuild any index from the artifacts themselves; returns the artifact count."""
        return sum(len(self.list(k)) for k in KINDS)

    @abstractmethod
    def put_job(self, id: str, state: dict[str, Any], *, durable: bool = True) -> None:
        """Write job ``id``'s state, replacing the earlier one, atomically (``durable``:
        flushed to disk before returning; progress updates may skip it)."""

    @abstractmethod
    def get_job(self, id: str) -> dict[str, Any] | None:
        """Job ``id``'s last written state, or ``None``."""
