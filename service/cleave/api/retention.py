"""Retention: a background sweep removes stored results — each with its fragments and
their meshes — that were not read for ``retention_days``, and then the least recently read
until they fit in ``retention_bytes``. Patterns, meshes and variant sets are kept.

"Read" is the last time any process sharing the store served the result (its JSON, its
GLB, a cached replay), as the store records it (:meth:`~cleave.store.Store.mark_read`: the
local store's record modification time, the S3 store's read marker; to within a minute),
else the time it was stored (``stored_at`` in its metadata). So a restart, or another
replica on the same store, sweeps in the same order. A removed result is recomputed, with
the same ID and bytes, when it is requested again.
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time

from cleave.errors import NotFoundError
from cleave.store import Artifact, Store

log = logging.getLogger("cleave.api")

DAY = 86400.0


class Retention:
    """The policy and its sweep (``start`` runs it every ``interval`` seconds)."""

    def __init__(self, store: Store, days: int, max_bytes: int, interval: float = 600.0) -> None:
        self.store = store
        self.days = days
        self.max_bytes = max_bytes
        self.interval = interval
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def active(self) -> bool:
        """Whether anything is ever removed."""
        return self.days > 0 or self.max_bytes > 0

    def read(self, result_id: str) -> None:
        """Note in the store that ``result_id`` was served now (only when anything is
        ever removed: otherwise nobody asks)."""
        if self.active:
            self.store.mark_read("results", result_id)

    def start(self) -> None:
        """Sweep in a background thread until :meth:`stop`."""
        if self.active and self._thread is None:
            self._thread = threading.Thread(target=self._loop, name="cleave-retention", daemon=True)
            self._thread.start()

    def stop(self) -> None:
        """Stop the background sweep."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10)

    def sweep(self, now: float | None = None) -> list[str]:
        """Apply the policy once; the IDs of the removed results."""
        if not self.active:
            return []
        now = time.time() if now is None else now
        reads = self.store.read_times("results")
        entries = sorted((_last_read(a, reads), a.id, self._bytes(a)) for a in self._results())
        removed: list[str] = []
        total = sum(size for _, _, size in entries)
        for stamp, rid, size in entries:  # oldest read first
            too_old = self.days > 0 and now - stamp > self.days * DAY
            too_big = self.max_bytes > 0 and total > self.max_bytes
            if not (too_old or too_big):
                break
            self._remove(rid)
            removed.append(rid)
            total -= size
        if removed:
            log.info("retention: removed %d result(s)", len(removed))
        return removed

    def _loop(self) -> None:
        while not self._stop.wait(self.interval):
            try:
                self.sweep()
            except Exception as exc:  # the next sweep tries again
                log.warning("retention sweep failed: %s", exc)

    def _results(self) -> list[Artifact]:
        return self.store.list("results")

    def _bytes(self, art: Artifact) -> int:
        total = art.size
        for fid in art.meta.get("fragments", []):
            for kind in ("fragments", "sources"):
                with contextlib.suppress(NotFoundError):
                    total += self.store.info(kind, fid).size
        return total

    def _remove(self, rid: str) -> None:
        """The result first (it exists only when whole), then its fragments and meshes."""
        try:
            fragments = list(self.store.info("results", rid).meta.get("fragments", []))
            self.store.delete("results", rid)
        except NotFoundError:
            return
        for fid in fragments:
            for kind in ("fragments", "sources"):
                with contextlib.suppress(NotFoundError):
                    self.store.delete(kind, fid)


def _last_read(art: Artifact, reads: dict[str, float]) -> float:
    """The later of the store's recorded read and ``stored_at`` (0 without either)."""
    stored = art.meta.get("stored_at")
    return max(reads.get(art.id, 0.0), float(stored) if stored is not None else 0.0)
