"""One fracture request: its result ID (known before any work), then either the stored
result (its GLB, or a replay of its frames) or a run, whose fragments stream as the
engine makes them and whose result is stored before it is acknowledged (the stream's
``TAIL``, the GLB)."""

from __future__ import annotations

import asyncio
import time
from collections.abc import AsyncGenerator, AsyncIterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

from cleave.api import backend, frames
from cleave.api.errors import domain_problem

if TYPE_CHECKING:
    from cleave.api.services.results import Results
    from cleave.engine import FractureRequest


class Fracture:
    """A fracture of ``source`` (a mesh or a stored fragment) with a stored pattern."""

    def __init__(
        self, results: Results, source: str, pattern_id: str, request: FractureRequest
    ) -> None:
        self.results = results
        self.source = source
        self.pattern_id = pattern_id
        self.request = request
        #: the result's ID (the ``Cleave-Result`` header)
        self.id = backend.result_id(source, pattern_id, request)
        cells = results.patterns.info(pattern_id).meta.get("cells")
        self._head = {"mesh": source, "pattern": pattern_id, "result": self.id, "cells": cells}

    def _finished(
        self,
        run: backend.Run,
        made: list[backend.FragmentOut],
        timings: dict[str, float],
        glb: bytes | None = None,
    ) -> backend.Finished:
        """This request's finished run, to be stored."""
        return backend.Finished(self.id, self.source, self.pattern_id, run, made, timings, glb)

    async def cached(self) -> bool:
        """Whether the result is stored (once a write of it in progress is done); a stored
        one counts as read (retention) and as a cache hit (metrics)."""
        await self.results.settle(self.id)
        if not self.results.store.exists("results", self.id):
            return False
        self.results.retention.read(self.id)
        self.results.cache_hit()
        return True

    def stored_glb(self) -> bytes:
        """The stored result's GLB."""
        return self.results.glb("results", self.id)

    async def compute_glb(self) -> bytes:
        """Run the fracture in a worker and store the result (written through: the ID
        the response names is stored); the result's GLB."""
        started = time.perf_counter()
        results = self.results

        def compute() -> bytes:
            run = results.run(self.source, self.pattern_id, self.request)
            made = list(run)
            whole = run.result_glb()
            seconds = time.perf_counter() - started
            results.fractured(seconds, len(made), run.fallback)
            done = self._finished(run, made, {"total": seconds}, whole)
            results.store_later(done).result()
            return whole

        return await results.pool.run(compute)

    async def replay(self) -> bytes:
        """The stored result as a whole stream: header, its fragments' frames (from the
        replay cache, else the store) and trailer."""
        results, rid = self.results, self.id
        count = len(results.store.info("results", rid).meta["fragments"])
        blob = results.replays.get(rid)
        if blob is None:
            stored = await asyncio.to_thread(results.stored_fragments, rid)
            blob = results.replays.put(rid, b"".join(f.frame for f in stored))
        return (
            frames.header(**self._head, fragments=count, cached=True)
            + blob
            + frames.trailer(fragments=count, cached=True, timings={})
        )

    async def start_stream(self, path: str) -> AsyncIterator[bytes]:
        """Start the run in a worker and wait for its first fragment, so that refusals
        (bad impact, overload) still raise here, before any status line; then the
        stream's frames (a later failure becomes a ``FAIL`` frame for ``path``)."""
        started = time.perf_counter()
        holder: list[backend.Run] = []

        def make() -> backend.Run:
            holder.append(self.results.run(self.source, self.pattern_id, self.request))
            return holder[0]

        items = self.results.pool.iterate(lambda: iter(make()))
        first: backend.FragmentOut | None
        try:
            first = await anext(items)
        except StopAsyncIteration:
            first = None
        first_at = time.perf_counter() - started
        return self._frames(_Running(items, holder, first, started, first_at), path)

    async def _frames(self, live: _Running, path: str) -> AsyncIterator[bytes]:
        """Header, fragments as they come, then (once the result is stored) the trailer."""
        results, rid, holder = self.results, self.id, live.holder
        made: list[backend.FragmentOut] = []
        count = holder[0].stream.count if holder and holder[0].stream is not None else None
        yield frames.header(**self._head, fragments=count, cached=False)
        try:
            if live.first is not None:
                made.append(live.first)
                yield live.first.frame
                async for frag in live.items:
                    made.append(frag)
                    yield frag.frame
            total = time.perf_counter() - live.started
            timings = {"first_fragment": live.first_at, "last_fragment": total}
            results.fractured(total, len(made), holder[0].fallback)
            results.replays.put(rid, b"".join(f.frame for f in made))
            # written through: TAIL acknowledges a stored result (a failure is a FAIL)
            stored = results.store_later(self._finished(holder[0], made, timings))
            await asyncio.wrap_future(stored)
            yield frames.trailer(fragments=len(made), cached=False, timings=timings)
        except Exception as exc:
            yield frames.failure(domain_problem(exc, path))
        finally:
            await live.items.aclose()


@dataclass(frozen=True)
class _Running:
    """A run started in a worker: its fragments as they come (the first already here)
    and when it started (the first fragment ``first_at`` seconds later)."""

    items: AsyncGenerator[backend.FragmentOut, None]
    holder: list[backend.Run]  # the run, once the worker has made it
    first: backend.FragmentOut | None
    started: float
    first_at: float
