"""A small thread-safe least-recently-used cache, bounded by entries and optionally by
a weight (bytes) per entry: the one used by the API's caches and the store's records."""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable
from typing import Generic, TypeVar

K = TypeVar("K")
V = TypeVar("V")


class LRU(Generic[K, V]):
    """At most ``size`` entries and, with ``weigh``, at most ``max_weight`` in total
    (an entry heavier than that alone is not kept)."""

    def __init__(
        self,
        size: int,
        weigh: Callable[[V], int] | None = None,
        max_weight: int | None = None,
    ) -> None:
        self.size = size
        self._weigh = weigh
        self._max_weight = max_weight
        self._weight = 0
        self._data: OrderedDict[K, tuple[V, int]] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: K) -> V | None:
        """The value for ``key`` (now the most recent), or ``None``."""
        with self._lock:
            hit = self._data.get(key)
            if hit is None:
                return None
            self._data.move_to_end(key)
            return hit[0]

    def put(self, key: K, value: V) -> V:
        """Keep ``value`` under ``key`` (evicting the least recent beyond the bounds)."""
        w = self._weigh(value) if self._weigh is not None else 0
        with self._lock:
            old = self._data.pop(key, None)
            if old is not None:
                self._weight -= old[1]
            if self._max_weight is not None and w > self._max_weight:
                return value
            self._data[key] = (value, w)
            self._weight += w
            while len(self._data) > self.size or (
                self._max_weight is not None and self._weight > self._max_weight
            ):
                _, (_, dropped) = self._data.popitem(last=False)
                self._weight -= dropped
        return value

    def pop(self, key: K) -> None:
        """Forget ``key``."""
        with self._lock:
            old = self._data.pop(key, None)
            if old is not None:
                self._weight -= old[1]

    def __len__(self) -> int:
        with self._lock:
            return len(self._data)
