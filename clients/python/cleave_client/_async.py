"""The asynchronous client (same methods as :class:`~cleave_client.Client`, awaited)."""

from __future__ import annotations

import asyncio
import time
from collections.abc import AsyncIterator, Callable
from contextlib import AbstractAsyncContextManager
from types import TracebackType
from typing import Any

import httpx

from cleave_client import _common as c
from cleave_client._errors import JobFailedError, JobTimeoutError, StreamError
from cleave_client._frames import FrameDecoder
from cleave_client._models import Fragment, StreamState

Progress = Callable[[float], None]


class AsyncFractureStream:
    """The fragments of a fracture as an async iterator (``async for frag in stream``).

    Create it with ``await client.fracture(...)``; :attr:`header` is available then,
    :attr:`trailer` after the last fragment. ``async with`` (or exhausting it) releases
    the connection.
    """

    def __init__(self, cm: AbstractAsyncContextManager[httpx.Response]) -> None:
        self._cm = cm
        self._response: httpx.Response | None = None
        self.state = StreamState()
        self._decoder = FrameDecoder()
        self._pending: list[Fragment] = []
        self._closed = False
        self._chunks: AsyncIterator[bytes] | None = None

    async def _open(self) -> AsyncFractureStream:
        self._response = await self._cm.__aenter__()
        if self._response.status_code >= 400:
            await self._response.aread()
            error = c.problem_of(self._response)
            await self.aclose()
            raise error
        self._chunks = self._response.aiter_bytes()
        while not self.state.header:
            if not await self._pump():
                break
        return self

    @property
    def header(self) -> dict[str, Any]:
        """The HEAD frame."""
        return self.state.header

    @property
    def trailer(self) -> dict[str, Any] | None:
        """The TAIL frame, once reached."""
        return self.state.trailer

    @property
    def result_id(self) -> str | None:
        """The stored result's ID."""
        return self.state.result_id

    async def _pump(self) -> bool:
        assert self._chunks is not None
        try:
            chunk = await anext(self._chunks)
        except StopAsyncIteration:
            return False
        except httpx.HTTPError as exc:
            raise StreamError(f"the fragment stream broke: {exc}") from exc
        for frame in self._decoder.feed(chunk):
            frag = self.state.accept(frame)
            if frag is not None:
                self._pending.append(frag)
        return True

    def __aiter__(self) -> AsyncIterator[Fragment]:
        return self._iterate()

    async def _iterate(self) -> AsyncIterator[Fragment]:
        try:
            while True:
                while self._pending:
                    yield self._pending.pop(0)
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
    """An asynchronous Cleave client (httpx); ``async with AsyncClient(url) as client``."""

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

    async def health(self) -> dict[str, Any]:
        """``GET /healthz``."""
        return c.as_dict(await self._http.get("/healthz"))

    async def ready(self) -> dict[str, Any]:
        """``GET /readyz``."""
        return c.as_dict(await self._http.get("/readyz"))

    async def create_pattern(
        self,
        kind: str,
        cells: int | None = None,
        *,
        seed: int = 0,
        region: str = "cube",
        **params: Any,
    ) -> dict[str, Any]:
        """Generate a pattern on the service; its metadata."""
        body = c.pattern_body(kind, cells, seed, region, params)
        return c.as_dict(await self._http.post("/v1/patterns", json=body))

    async def upload_pattern(self, data: c.FileInput) -> dict[str, Any]:
        """Upload a pattern file; its metadata."""
        blob, _ = c.read_input(data)
        r = await self._http.post(
            "/v1/patterns", content=blob, headers={"content-type": c.PATTERN_MEDIA}
        )
        return c.as_dict(r)

    async def list_patterns(self) -> list[dict[str, Any]]:
        """Every stored pattern's metadata."""
        return list(c.as_dict(await self._http.get("/v1/patterns"))["patterns"])

    async def get_pattern(self, pattern_id: str) -> dict[str, Any]:
        """A pattern's metadata."""
        return c.as_dict(await self._http.get(f"/v1/patterns/{pattern_id}"))

    async def download_pattern(self, pattern_id: str) -> bytes:
        """A pattern's file."""
        return c.check(await self._http.get(f"/v1/patterns/{pattern_id}/file")).content

    async def start_mesh_upload(
        self,
        data: c.FileInput,
        *,
        name: str | None = None,
        format: str | None = None,
        max_hull_vertices: int | None = None,
    ) -> dict[str, Any]:
        """Upload a mesh file; the preparation job without waiting."""
        blob, filename = c.read_input(data)
        params: dict[str, Any] = {
            k: v
            for k, v in (
                ("name", name),
                ("format", format),
                ("max_hull_vertices", max_hull_vertices),
            )
            if v is not None
        }
        r = await self._http.post(
            "/v1/meshes",
            content=blob,
            params=params,
            headers={"content-type": c.mesh_media(filename, format)},
        )
        return c.as_dict(r)

    async def wait_job(
        self,
        job_id: str,
        *,
        progress: Progress | None = None,
        timeout: float = 600.0,
        poll: float = 0.1,
    ) -> dict[str, Any]:
        """Poll a job until it finishes; ``progress(fraction)`` on every change."""
        deadline = time.monotonic() + timeout
        last = -1.0
        while True:
            job = c.as_dict(await self._http.get(f"/v1/jobs/{job_id}"))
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
        progress: Progress | None = None,
        timeout: float = 600.0,
    ) -> dict[str, Any]:
        """Upload a mesh and wait for its preparation; the prepared mesh's metadata."""
        job = await self.start_mesh_upload(
            data, name=name, format=format, max_hull_vertices=max_hull_vertices
        )
        done = await self.wait_job(job["id"], progress=progress, timeout=timeout)
        return await self.get_mesh(str(done["result"]["mesh_id"]))

    async def get_mesh(self, mesh_id: str) -> dict[str, Any]:
        """A prepared mesh's metadata."""
        return c.as_dict(await self._http.get(f"/v1/meshes/{mesh_id}"))

    async def list_meshes(self) -> list[dict[str, Any]]:
        """Every prepared mesh's metadata."""
        return list(c.as_dict(await self._http.get("/v1/meshes"))["meshes"])

    async def delete_mesh(self, mesh_id: str) -> None:
        """Delete a prepared mesh."""
        c.check(await self._http.delete(f"/v1/meshes/{mesh_id}"))

    async def fracture(
        self,
        mesh_id: str,
        pattern: c.PatternRef,
        impact: c.Vec3,
        *,
        direction: c.Vec3 | None = None,
        radius: float | None = None,
        scale: float | None = None,
        seed: int = 0,
        options: dict[str, Any] | None = None,
    ) -> AsyncFractureStream:
        """Fracture a mesh; ``async for`` over the result for fragments as they arrive."""
        body = c.fracture_body(pattern, impact, direction, radius, scale, seed, options)
        return await self._stream(f"/v1/meshes/{mesh_id}/fracture", body)

    async def fracture_fragment(
        self,
        fragment_id: str,
        pattern: c.PatternRef,
        impact: c.Vec3,
        *,
        direction: c.Vec3 | None = None,
        radius: float | None = None,
        scale: float | None = None,
        seed: int = 0,
        options: dict[str, Any] | None = None,
    ) -> AsyncFractureStream:
        """Fracture a fragment of an earlier result again."""
        body = c.fracture_body(pattern, impact, direction, radius, scale, seed, options)
        return await self._stream(f"/v1/fragments/{fragment_id}/fracture", body)

    async def fracture_glb(
        self,
        mesh_id: str,
        pattern: c.PatternRef,
        impact: c.Vec3,
        *,
        direction: c.Vec3 | None = None,
        radius: float | None = None,
        scale: float | None = None,
        seed: int = 0,
        options: dict[str, Any] | None = None,
    ) -> bytes:
        """Fracture a mesh and get one GLB."""
        body = c.fracture_body(pattern, impact, direction, radius, scale, seed, options)
        r = await self._http.post(
            f"/v1/meshes/{mesh_id}/fracture", json=body, headers={"accept": c.GLB}
        )
        return c.check(r).content

    async def _stream(self, path: str, body: dict[str, Any]) -> AsyncFractureStream:
        cm = self._http.stream("POST", path, json=body, headers={"accept": c.FRAMES})
        return await AsyncFractureStream(cm)._open()

    async def get_result(self, result_id: str) -> dict[str, Any]:
        """A stored result's metadata."""
        return c.as_dict(await self._http.get(f"/v1/results/{result_id}"))

    async def download_result(self, result_id: str) -> bytes:
        """A stored result as one GLB."""
        return c.check(await self._http.get(f"/v1/results/{result_id}/glb")).content

    async def download_fragment(self, fragment_id: str) -> bytes:
        """A stored fragment as GLB."""
        return c.check(await self._http.get(f"/v1/fragments/{fragment_id}/glb")).content

    # -- swap variants ------------------------------------------------------------------

    async def start_variants(
        self,
        mesh_id: str,
        pattern: c.PatternRef,
        count: int,
        *,
        seed: int = 0,
        radius: float | None = None,
        scale: float | None = None,
        options: dict[str, Any] | None = None,
    ) -> dict[str, Any]:
        """Start building a variant set; the job (``202``) without waiting."""
        body = c.variants_body(pattern, count, seed, radius, scale, options)
        return c.as_dict(await self._http.post(f"/v1/meshes/{mesh_id}/variants", json=body))

    async def build_variants(
        self,
        mesh_id: str,
        pattern: c.PatternRef,
        count: int,
        *,
        seed: int = 0,
        radius: float | None = None,
        scale: float | None = None,
        options: dict[str, Any] | None = None,
        progress: Progress | None = None,
        timeout: float = 1800.0,
    ) -> dict[str, Any]:
        """Build a variant set and wait for it; its manifest (sites, normals, IDs)."""
        job = await self.start_variants(
            mesh_id, pattern, count, seed=seed, radius=radius, scale=scale, options=options
        )
        done = await self.wait_job(job["id"], progress=progress, timeout=timeout)
        set_id = str(done["result"]["set_id"])
        sets = (await self.list_variants(mesh_id))["sets"]
        return next(s for s in sets if s["id"] == set_id)

    async def list_variants(self, mesh_id: str) -> dict[str, Any]:
        """A mesh's variant sets and the ``current`` one."""
        return c.as_dict(await self._http.get(f"/v1/meshes/{mesh_id}/variants"))

    async def swap(
        self,
        mesh_id: str,
        impact: c.Vec3,
        *,
        direction: c.Vec3 | None = None,
        set_id: str | None = None,
    ) -> dict[str, Any]:
        """The best variant for an impact: ``variant_id``, ``distance``, ``transform``…"""
        body = c.swap_body(impact, direction, set_id)
        return c.as_dict(await self._http.post(f"/v1/meshes/{mesh_id}/swap", json=body))

    async def download_variant(self, variant_id: str) -> bytes:
        """A variant's GLB."""
        return c.check(await self._http.get(f"/v1/variants/{variant_id}")).content
