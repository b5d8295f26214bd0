"""The asynchronous client: :class:`AsyncClient` and :class:`AsyncFractureStream`.

``_async.py`` is the one source of both clients: ``clients/python/scripts/unasync.py``
writes ``_sync.py`` from it, the same code without ``async``/``await`` (and the ``Async``
prefix). Edit ``_async.py`` and run the script; a test fails when ``_sync.py`` is stale.
Request bodies and response checks live in ``_common.py``.
"""

from __future__ import annotations

import asyncio
import time
from collections import deque
from collections.abc import AsyncIterator
from contextlib import AbstractAsyncContextManager
from types import TracebackType
from typing import Any, Unpack

import httpx

from cleave_client import _common as c
from cleave_client._errors import JobFailedError, JobTimeoutError, StreamError
from cleave_client._frames import FrameDecoder
from cleave_client._models import (
    Fragment,
    FragmentMeta,
    ResultInfo,
    StreamHeader,
    StreamState,
    StreamTrailer,
)
from cleave_client._openapi import (
    FractureRequest,
    Health,
    JobInfo,
    MeshInfo,
    MeshList,
    PatternCells,
    PatternInfo,
    PatternList,
    Ready,
    SwapAnswer,
    VariantSetInfo,
    VariantSetList,
)


class AsyncFractureStream:
    """The fragments of a fracture, yielded as their frames arrive
    (``async for fragment in stream``).

    Made by ``await client.fracture(...)``: :attr:`header` is there on return,
    :attr:`trailer` after the last fragment. Iterate it once; ``async with`` (or
    exhausting it) releases the connection. A failure after the stream started raises
    :class:`~cleave_client.StreamError`.
    """

    def __init__(self, cm: AbstractAsyncContextManager[httpx.Response]) -> None:
        self._cm = cm
        self.state = StreamState()
        self._decoder = FrameDecoder()
        self._pending: deque[Fragment] = deque()
        self._closed = False
        self._chunks: AsyncIterator[bytes] | None = None

    async def _open(self) -> AsyncFractureStream:
        """Send the request and read up to the HEAD frame (raise the problem if refused)."""
        response = await self._cm.__aenter__()
        try:
            if response.status_code >= 400:
                await response.aread()
                raise c.problem_of(response)
            self._chunks = response.aiter_bytes()
            while self.state.header is None:
                if not await self._pump():
                    raise StreamError("the fragment stream ended before its HEAD frame")
        except BaseException:
            await self.aclose()
            raise
        return self

    @property
    def header(self) -> StreamHeader:
        """The HEAD frame (IDs, cell count, the fragment count if known)."""
        if self.state.header is None:
            raise StreamError("the stream has no HEAD frame")
        return self.state.header

    @property
    def trailer(self) -> StreamTrailer | None:
        """The TAIL frame (status, fragment count, timings), once reached."""
        return self.state.trailer

    @property
    def result_id(self) -> str | None:
        """The stored result's ID (for ``download_result``)."""
        return self.state.result_id

    async def _pump(self) -> bool:
        """Decode the next chunk; ``False`` at the end of the body."""
        assert self._chunks is not None
        try:
            chunk = await anext(self._chunks)
        except StopAsyncIteration:
            return False
        except httpx.HTTPError as exc:
            raise StreamError(f"the fragment stream broke: {exc}") from exc
        for frame in self._decoder.feed(chunk):
            fragment = self.state.accept(frame)
            if fragment is not None:
                self._pending.append(fragment)
        return True

    def __aiter__(self) -> AsyncIterator[Fragment]:
        return self._iterate()

    async def _iterate(self) -> AsyncIterator[Fragment]:
        try:
            while True:
                while self._pending:
                    yield self._pending.popleft()
                if self.state.trailer is not None:
                    return
                if not await self._pump():
                    raise StreamError("the fragment stream ended before its TAIL frame")
        finally:
            await self.aclose()

    async def aclose(self) -> None:
        """Release the connection."""
        if not self._closed:
            self._closed = True
            await self._cm.__aexit__(None, None, None)

    async def __aenter__(self) -> AsyncFractureStream:
        return self

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        await self.aclose()


class AsyncClient:
    """The asynchronous Cleave client (httpx).

    ``AsyncClient("http://127.0.0.1:8000", api_key=...)``; use it with ``async with`` or
    call :meth:`aclose`. Methods return the service's JSON as the TypedDicts of
    :mod:`cleave_client.types`; errors are raised as :class:`~cleave_client.APIError`
    subclasses carrying the problem details.
    """

    def __init__(
        self,
        base_url: str = "http://127.0.0.1:8000",
        *,
        api_key: str | None = None,
        timeout: float = 60.0,
        transport: httpx.AsyncBaseTransport | None = None,
    ) -> None:
        self._http = httpx.AsyncClient(
            base_url=base_url,
            headers=c.headers(api_key),
            timeout=timeout,
            transport=transport,
        )

    async def aclose(self) -> None:
        """Close the connection pool."""
        await self._http.aclose()

    async def __aenter__(self) -> AsyncClient:
        return self

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        await self.aclose()

    async def _json(self, path: str, model: type[c.Model]) -> c.Model:
        return c.parse(await self._http.get(path), model)

    async def _bytes(self, path: str) -> bytes:
        return c.check(await self._http.get(path)).content

    # -- service --------------------------------------------------------------------

    async def health(self) -> Health:
        """``GET /healthz``."""
        return await self._json("/healthz", Health)

    async def ready(self) -> Ready:
        """``GET /readyz`` (raises :class:`OverloadedError` while warming up)."""
        return await self._json("/readyz", Ready)

    # -- patterns ---------------------------------------------------------------------

    async def create_pattern(
        self,
        kind: str,
        cells: int | None = None,
        *,
        seed: int = 0,
        region: str = "cube",
        **params: Any,
    ) -> PatternInfo:
        """Generate a pattern on the service (same parameters, same ID); its metadata."""
        body = c.pattern_body(kind, cells, seed, region, params)
        return c.parse(await self._http.post("/v1/patterns", json=body), PatternInfo)

    async def upload_pattern(self, data: c.FileInput) -> PatternInfo:
        """Upload a pattern file (``.cpat`` bytes or path); its metadata."""
        blob, _ = c.read_input(data)
        headers = {"content-type": c.PATTERN_MEDIA}
        r = await self._http.post("/v1/patterns", content=blob, headers=headers)
        return c.parse(r, PatternInfo)

    async def list_patterns(self) -> list[PatternInfo]:
        """Every stored pattern's metadata."""
        return (await self._json("/v1/patterns", PatternList))["patterns"]

    async def get_pattern(self, pattern_id: str) -> PatternInfo:
        """A pattern's metadata."""
        return await self._json(f"/v1/patterns/{pattern_id}", PatternInfo)

    async def download_pattern(self, pattern_id: str) -> bytes:
        """A pattern's file."""
        return await self._bytes(f"/v1/patterns/{pattern_id}/file")

    async def pattern_cells(self, pattern_id: str) -> PatternCells:
        """Every cell of a pattern as JSON."""
        return await self._json(f"/v1/patterns/{pattern_id}/cells", PatternCells)

    # -- meshes -----------------------------------------------------------------------

    async def start_mesh_upload(
        self,
        data: c.FileInput,
        *,
        name: str | None = None,
        format: str | None = None,
        max_hull_vertices: int | None = None,
    ) -> JobInfo:
        """Upload a mesh file; the preparation job (``202``) without waiting."""
        blob, filename = c.read_input(data)
        params = c.upload_params(name, format, max_hull_vertices)
        headers = {"content-type": c.mesh_media(filename, format)}
        r = await self._http.post("/v1/meshes", content=blob, params=params, headers=headers)
        return c.parse(r, JobInfo)

    async def wait_job(
        self,
        job_id: str,
        *,
        progress: c.Progress | None = None,
        timeout: float = 600.0,
        poll: float = 0.1,
    ) -> JobInfo:
        """Poll a job until it finishes; ``progress(fraction)`` on every change."""
        deadline = time.monotonic() + timeout
        last = -1.0
        while True:
            job = await self._json(f"/v1/jobs/{job_id}", JobInfo)
            if progress is not None and job["progress"] != last:
                last = float(job["progress"])
                progress(last)
            if job["status"] == "succeeded":
                return job
            if job["status"] == "failed":
                raise JobFailedError(job)
            if time.monotonic() > deadline:
                raise JobTimeoutError(f"job {job_id} still {job['status']} after {timeout} s")
            await asyncio.sleep(poll)

    async def upload_mesh(
        self,
        data: c.FileInput,
        *,
        name: str | None = None,
        format: str | None = None,
        max_hull_vertices: int | None = None,
        progress: c.Progress | None = None,
        timeout: float = 600.0,
    ) -> MeshInfo:
        """Upload a mesh and wait for its preparation; the prepared mesh's metadata."""
        job = await self.start_mesh_upload(
            data,
            name=name,
            format=format,
            max_hull_vertices=max_hull_vertices,
        )
        done = await self.wait_job(job["id"], progress=progress, timeout=timeout)
        return await self.get_mesh(c.job_result(done, "mesh_id"))

    async def get_mesh(self, mesh_id: str) -> MeshInfo:
        """A prepared mesh's metadata (diagnosis, repairs, decomposition)."""
        return await self._json(f"/v1/meshes/{mesh_id}", MeshInfo)

    async def list_meshes(self) -> list[MeshInfo]:
        """Every prepared mesh's metadata."""
        return (await self._json("/v1/meshes", MeshList))["meshes"]

    async def download_mesh(self, mesh_id: str) -> bytes:
        """A prepared mesh's artifact."""
        return await self._bytes(f"/v1/meshes/{mesh_id}/file")

    async def delete_mesh(self, mesh_id: str) -> None:
        """Delete a prepared mesh."""
        c.check(await self._http.delete(f"/v1/meshes/{mesh_id}"))

    # -- fracture ---------------------------------------------------------------------

    async def fracture(
        self,
        mesh_id: str,
        pattern: c.PatternRef,
        impact: c.Vec3,
        **args: Unpack[c.FractureArgs],
    ) -> AsyncFractureStream:
        """Fracture a mesh; iterate the stream (``async for``) for fragments as they arrive."""
        body = c.fracture_body(pattern, impact, args)
        return await self._stream(f"/v1/meshes/{mesh_id}/fracture", body)

    async def fracture_fragment(
        self,
        fragment_id: str,
        pattern: c.PatternRef,
        impact: c.Vec3,
        **args: Unpack[c.FractureArgs],
    ) -> AsyncFractureStream:
        """Fracture a fragment of an earlier result again."""
        body = c.fracture_body(pattern, impact, args)
        return await self._stream(f"/v1/fragments/{fragment_id}/fracture", body)

    async def fracture_glb(
        self,
        mesh_id: str,
        pattern: c.PatternRef,
        impact: c.Vec3,
        **args: Unpack[c.FractureArgs],
    ) -> bytes:
        """Fracture a mesh and get one GLB (a node per fragment, physics in extras)."""
        body = c.fracture_body(pattern, impact, args)
        path, headers = f"/v1/meshes/{mesh_id}/fracture", {"accept": c.GLB}
        return c.check(await self._http.post(path, json=body, headers=headers)).content

    async def _stream(self, path: str, body: FractureRequest) -> AsyncFractureStream:
        cm = self._http.stream("POST", path, json=body, headers={"accept": c.FRAMES})
        return await AsyncFractureStream(cm)._open()

    async def get_result(self, result_id: str) -> ResultInfo:
        """A stored result's metadata."""
        return await self._json(f"/v1/results/{result_id}", ResultInfo)

    async def download_result(self, result_id: str) -> bytes:
        """A stored result as one GLB."""
        return await self._bytes(f"/v1/results/{result_id}/glb")

    async def get_fragment(self, fragment_id: str) -> FragmentMeta:
        """A stored fragment's metadata."""
        return await self._json(f"/v1/fragments/{fragment_id}", FragmentMeta)

    async def download_fragment(self, fragment_id: str) -> bytes:
        """A stored fragment as GLB."""
        return await self._bytes(f"/v1/fragments/{fragment_id}/glb")

    # -- swap variants ------------------------------------------------------------------

    async def start_variants(
        self,
        mesh_id: str,
        pattern: c.PatternRef,
        count: int,
        **args: Unpack[c.VariantArgs],
    ) -> JobInfo:
        """Start building a variant set; the job (``202``) without waiting."""
        body = c.variants_body(pattern, count, args)
        r = await self._http.post(f"/v1/meshes/{mesh_id}/variants", json=body)
        return c.parse(r, JobInfo)

    async def build_variants(
        self,
        mesh_id: str,
        pattern: c.PatternRef,
        count: int,
        *,
        progress: c.Progress | None = None,
        timeout: float = 1800.0,
        **args: Unpack[c.VariantArgs],
    ) -> VariantSetInfo:
        """Build a variant set and wait for it; its manifest (sites, normals, IDs)."""
        job = await self.start_variants(mesh_id, pattern, count, **args)
        done = await self.wait_job(job["id"], progress=progress, timeout=timeout)
        set_id = c.job_result(done, "set_id")
        sets = (await self.list_variants(mesh_id))["sets"]
        return next(s for s in sets if s["id"] == set_id)

    async def list_variants(self, mesh_id: str) -> VariantSetList:
        """A mesh's variant sets and the ``current`` one."""
        return await self._json(f"/v1/meshes/{mesh_id}/variants", VariantSetList)

    async def swap(
        self,
        mesh_id: str,
        impact: c.Vec3,
        *,
        direction: c.Vec3 | None = None,
        set_id: str | None = None,
    ) -> SwapAnswer:
        """The best variant for an impact: ``variant_id``, ``distance``, ``transform``…"""
        body = c.swap_body(impact, direction, set_id)
        return c.parse(await self._http.post(f"/v1/meshes/{mesh_id}/swap", json=body), SwapAnswer)

    async def download_variant(self, variant_id: str) -> bytes:
        """A variant's GLB."""
        return await self._bytes(f"/v1/variants/{variant_id}")
