"""CPU-heavy work off the event loop: a thread pool sized to the machine, bounded.

At most ``workers`` tasks run at once and at most ``queue_size`` more wait; a task
beyond that is refused at once with :class:`~cleave.api.errors.OverloadedError` (503 with
``Retry-After``) instead of piling up. The heavy kernels (numpy, numba, manifold3d)
release the GIL, so threads run them in parallel while the event loop stays free.
"""

from __future__ import annotations

import asyncio
import threading
from collections.abc import AsyncGenerator, Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any, TypeVar

from cleave.api.errors import OverloadedError

T = TypeVar("T")

_DONE = object()


class WorkPool:
    """A bounded thread pool for CPU-heavy work."""

    def __init__(self, workers: int, queue_size: int, retry_after: int) -> None:
        self.workers = workers
        self.capacity = workers + queue_size
        self.retry_after = retry_after
        self._executor = ThreadPoolExecutor(workers, thread_name_prefix="cleave-worker")
        self._lock = threading.Lock()
        self._admitted = 0

    @property
    def admitted(self) -> int:
        """Tasks running or waiting."""
        return self._admitted

    def _admit(self) -> None:
        with self._lock:
            if self._admitted >= self.capacity:
                raise OverloadedError(
                    f"all {self.workers} workers are busy and {self.capacity - self.workers} "
                    "requests are already waiting; retry later",
                    self.retry_after,
                )
            self._admitted += 1

    def _release(self) -> None:
        with self._lock:
            self._admitted -= 1

    def submit(self, fn: Callable[..., T], *args: Any) -> Future[T]:
        """Start ``fn(*args)`` in a worker (refused with 503 when the queue is full)."""
        self._admit()
        try:
            future = self._executor.submit(fn, *args)
        except BaseException:
            self._release()
            raise
        future.add_done_callback(lambda _f: self._release())
        return future

    async def run(self, fn: Callable[..., T], *args: Any) -> T:
        """Await ``fn(*args)`` run in a worker."""
        return await asyncio.wrap_future(self.submit(fn, *args))

    async def iterate(self, make: Callable[[], Iterator[T]]) -> AsyncGenerator[T, None]:
        """Run the iterator ``make()`` in a worker, yielding its items as they are made.

        If the consumer stops early (a client disconnects), the worker stops at its next
        item. Exceptions raised by the iterator are re-raised here.
        """
        loop = asyncio.get_running_loop()
        queue: asyncio.Queue[Any] = asyncio.Queue()
        stop = threading.Event()

        def produce() -> None:
            try:
                for item in make():
                    loop.call_soon_threadsafe(queue.put_nowait, (True, item))
                    if stop.is_set():
                        return
                loop.call_soon_threadsafe(queue.put_nowait, (True, _DONE))
            except BaseException as exc:
                loop.call_soon_threadsafe(queue.put_nowait, (False, exc))

        future = self.submit(produce)
        try:
            while True:
                ok, item = await queue.get()
                if not ok:
                    raise item
                if item is _DONE:
                    break
                yield item
        finally:
            stop.set()
            if not future.done():
                # Let the worker notice; don't wait for it on the event loop.
                future.add_done_callback(lambda _f: None)

    def shutdown(self) -> None:
        """Stop accepting work; running tasks finish in the background."""
        self._executor.shutdown(wait=False, cancel_futures=True)
