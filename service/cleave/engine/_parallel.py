"""Running a GIL-free compiled kernel over parts of its range on the engine's threads.

A fracture is one request on one worker thread; on an otherwise idle machine its
largest independent passes (render attributes, GLB vertices, physics sums) split over
the cores. The kernels run with ``nogil=True`` and write disjoint output rows, so the
result is the same, byte for byte, whatever the number of threads. With every core busy
(several requests at once) a part that no engine thread has started yet is run by the
caller itself, so a request never waits behind another one's work.

``CLEAVE_ENGINE_THREADS`` sets the number of threads a pass uses (unset or ``0``: the
number of cores; at most 8; ``1``: no extra threads), read by :mod:`cleave.env` as the
service's settings read it: a value that is not a whole number >= 0 is refused
(:class:`~cleave.errors.SettingError`), never taken for another. The service passes its
setting in with :func:`set_engine_threads`.

BLAS (numpy's OpenBLAS) runs on one thread in a process that imports the engine
(:func:`single_threaded_blas`): the engine splits its own work, and a product over
OpenBLAS's size threshold would start BLAS's threads, which then spin for milliseconds,
taking the cores the engine's threads need.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from cleave.env import env_setting

T = TypeVar("T")

_MAX_THREADS = 8
_pool: ThreadPoolExecutor | None = None
_pool_lock = threading.Lock()
_configured: int | None = None


def set_engine_threads(threads: int | None) -> None:
    """Use ``threads`` (1 to 8) from now on; ``None`` or 0: the environment's setting."""
    global _configured
    _configured = max(1, min(int(threads), _MAX_THREADS)) if threads else None


def engine_threads() -> int:
    """Threads a pass is split over: :func:`set_engine_threads`, else
    ``CLEAVE_ENGINE_THREADS`` (:class:`~cleave.errors.SettingError` when it is not a
    whole number >= 0), else the cores; at most 8."""
    if _configured is not None:
        return _configured
    threads = env_setting("engine_threads", "int", minimum=0) or os.cpu_count() or 1
    return max(1, min(int(threads), _MAX_THREADS))


def _executor() -> ThreadPoolExecutor:
    """The engine's threads (started as parts need them, at most 7 besides the caller)."""
    global _pool
    with _pool_lock:
        if _pool is None:
            _pool = ThreadPoolExecutor(_MAX_THREADS - 1, thread_name_prefix="cleave-engine")
        return _pool


def run_parts(fn: Callable[..., T], parts: Sequence[tuple[Any, ...]]) -> list[T]:
    """``[fn(*part) for part in parts]``, the first part in the calling thread and the
    others on the engine's threads at the same time (a part no thread has started is run
    here); one after the other when the engine has one thread."""
    if len(parts) <= 1 or engine_threads() <= 1:
        return [fn(*part) for part in parts]
    pool = _executor()
    futures: list[Future[T]] = [pool.submit(fn, *part) for part in parts[1:]]
    out: list[T] = []
    try:
        out.append(fn(*parts[0]))
    finally:
        for fut, part in zip(futures, parts[1:], strict=True):
            out.append(fn(*part) if fut.cancel() else fut.result())
    return out


def run_pulled(fn: Callable[..., T], parts: Sequence[tuple[Any, ...]]) -> list[T]:
    """``[fn(*part) for part in parts]``, the parts taken in order, one at a time, by the
    calling thread and the engine's threads as each becomes free (parts of uneven cost
    balance out); a part is run by one thread only, and a thread that starts after the
    last part is taken does nothing. The first failure (by part) is raised."""
    threads = min(engine_threads(), len(parts))
    if threads <= 1:
        return [fn(*part) for part in parts]
    results: list[Any] = [None] * len(parts)
    errors: list[tuple[int, BaseException]] = []
    taken = iter(range(len(parts)))
    lock = threading.Lock()

    def drain() -> None:
        while True:
            with lock:
                i = next(taken, -1)
            if i < 0:
                return
            try:
                results[i] = fn(*parts[i])
            except BaseException as exc:  # re-raised by the caller, by part
                errors.append((i, exc))

    pool = _executor()
    futures = [pool.submit(drain) for _ in range(threads - 1)]
    try:
        drain()
    finally:
        for fut in futures:
            if not fut.cancel():
                fut.result()
    if errors:
        raise min(errors, key=lambda e: e[0])[1]
    return results


#: The least work (rows, triangles) worth a part of its own: smaller passes stay whole.
MIN_PART = 2048


def split_even(n: int, parts: int | None = None, min_size: int = MIN_PART) -> list[tuple[int, int]]:
    """``[lo, hi)`` ranges covering ``range(n)`` in ``parts`` (default: the engine's
    threads) nearly equal pieces of at least ``min_size`` (one piece when ``n`` is
    smaller), none empty."""
    k = max(1, min(engine_threads() if parts is None else parts, n // max(min_size, 1)))
    bounds = [n * i // k for i in range(k + 1)]
    return [(bounds[i], bounds[i + 1]) for i in range(k)]


def split_weighted(
    weights: NDArray[np.int64], parts: int | None = None, min_total: int = MIN_PART
) -> list[tuple[int, int]]:
    """``[lo, hi)`` ranges of items whose ``weights`` add up to nearly equal totals of
    about ``min_total`` or more (one range when they add up to less)."""
    n = len(weights)
    cum = np.cumsum(weights)
    total = int(cum[-1]) if n else 0
    k = max(1, min(engine_threads() if parts is None else parts, n, total // max(min_total, 1)))
    if k == 1:
        return [(0, n)]
    cuts = [0]
    for i in range(1, k):
        cuts.append(max(cuts[-1], int(np.searchsorted(cum, total * i / k))))
    cuts.append(n)
    return [(cuts[i], cuts[i + 1]) for i in range(k) if cuts[i + 1] > cuts[i]]


def single_threaded_blas() -> None:
    """Limit every BLAS library this process has loaded to one thread (for good)."""
    threadpool_limits(1, user_api="blas")


def engine_ready() -> None:
    """Start the engine's threads (at warm-up, so no request pays for it)."""
    if engine_threads() > 1:
        run_parts(lambda: None, [(), ()])
