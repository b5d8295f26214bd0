"""The bounded work pool: results, streaming iteration, refusal when full."""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Iterator

import pytest

from cleave.api.errors import OverloadedError
from cleave.api.workers import WorkPool


def test_run_and_capacity() -> None:
    pool = WorkPool(workers=1, queue_size=1, retry_after=4)
    release = threading.Event()
    try:
        a = pool.submit(release.wait, 10)
        b = pool.submit(lambda: 42)
        assert pool.admitted == 2
        with pytest.raises(OverloadedError) as err:
            pool.submit(lambda: 0)
        assert err.value.status == 503 and err.value.headers["Retry-After"] == "4"
        release.set()
        assert a.result(timeout=5) is True and b.result(timeout=5) == 42
        deadline = time.monotonic() + 5
        while pool.admitted and time.monotonic() < deadline:
            time.sleep(0.01)
        assert pool.admitted == 0
        assert asyncio.run(pool.run(sum, [1, 2, 3])) == 6
    finally:
        release.set()
        pool.shutdown()


def test_iterate_streams_items_before_the_end() -> None:
    pool = WorkPool(workers=2, queue_size=0, retry_after=1)
    gate = threading.Event()

    def slow() -> Iterator[int]:
        yield 1
        gate.wait(10)  # the consumer must see item 1 while this waits
        yield 2

    async def main() -> list[int]:
        out = []
        async for item in pool.iterate(slow):
            out.append(item)
            gate.set()
        return out

    try:
        assert asyncio.run(main()) == [1, 2]
    finally:
        pool.shutdown()


def test_iterate_reraises_and_stops_early() -> None:
    pool = WorkPool(workers=1, queue_size=0, retry_after=1)
    made: list[int] = []

    def failing() -> Iterator[int]:
        yield 1
        raise ValueError("broken cell")

    def endless() -> Iterator[int]:
        for i in range(10_000):
            made.append(i)
            time.sleep(0.001)
            yield i

    async def consume_failing() -> list[int]:
        return [item async for item in pool.iterate(failing)]

    async def take_two() -> list[int]:
        out = []
        gen = pool.iterate(endless)
        async for item in gen:
            out.append(item)
            if len(out) == 2:
                break
        await gen.aclose()
        return out

    def wait_idle() -> None:
        # A worker releases its slot just after its last item is handed over.
        deadline = time.monotonic() + 5
        while pool.admitted and time.monotonic() < deadline:
            time.sleep(0.01)

    try:
        with pytest.raises(ValueError, match="broken cell"):
            asyncio.run(consume_failing())
        wait_idle()
        assert pool.admitted == 0
        assert asyncio.run(take_two()) == [0, 1]
        wait_idle()
        assert pool.admitted == 0 and len(made) < 10_000  # the worker stopped
    finally:
        pool.shutdown()
