"""The synchronous client."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager
from types import TracebackType
from typing import Any

import httpx

from cleave_client import _common as c
from cleave_client._errors import JobFailedError, JobTimeoutError, StreamError
from cleave_client._frames import FrameDecoder
from cleave_client._models import Fragment, StreamState

Progress = Callable[[float], None]


class FractureStream:
    """The fragments of a fracture, yielded as their frames arrive.

    Iterate it (once); :attr:`header` is available on creation, :attr:`trailer` after
    the last fragment. Use it as a context manager (or exhaust it) to release the
    connection. A failure after the stream started raises :class:`StreamError`.
    """

    def __init__(self, cm: AbstractContextManager[httpx.Response]) -> None:
        self._cm = cm
        self._response = cm.__enter__()
        if self._response.status_code >= 400:
            self._response.read()
            error = c.problem_of(self._response)
            self.close()
            raise error
        self.state = StreamState()
        self._decoder = FrameDecoder()
        self._chunks = self._response.iter_bytes()
        self._pending: list[Fragment] = []
        self._closed = False
        while not self.state.header:
            if not self._pump():
                break

    @property
    def header(self) -> dict[str, Any]:
        """The HEAD frame (IDs, cell count, fragment count if known)."""
        return self.state.header

    @property
    def trailer(self) -> dict[str, Any] | None:
        """The TAIL frame (status, fragment count, timings), once reached."""
        return self.state.trailer

    @property
    def result_id(self) -> str | None:
        """The stored result's ID."""
        return self.state.result_id

    def _pump(self) -> bool:
        try:
            chunk = next(self._chunks)
        except StopIteration:
            return False
        except httpx.HTTPError as exc:
            raise StreamError(f"the fragment stream broke: {exc}") from exc
        for frame in self._decoder.feed(chunk):
            frag = self.state.accept(frame)
            if frag is not None:
                self._pending.append(frag)
        return True

    def __iter__(self) -> Iterator[Fragment]:
        try:
            while True:
                while self._pending:
                    yield self._pending.pop(0)
                if self.state.trailer is not None:
                    return
                if not self._pump():
                    raise StreamError("the fragment stream ended before its TAIL frame")
        finally:
            self.close()

    def close(self) -> None:
        """Release the connection."""
        if not getattr(self, "_closed", False):
            self._closed = True
            self._cm.__exit__(None, None, None)

    def __enter__(self) -> FractureStream:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


class Client:
    """A synchronous Cleave client (httpx).

    ``Client("http://127.0.0.1:8000", api_key=...)``; use as a context manager or call
    :meth:`close`. Errors are raised as :class:`~cleave_client.APIError` subclasses
    carrying the problem details.
    """

    def __init__(
        self,
        base_url: str = "http://127.0.0.1:8000",
        *,
        api_key: str | None = None,
        timeout: float = 60.0,
        transport: httpx.BaseTransport | None = None,
    ) -> None:
        self._http = httpx.Client(
            base_url=base_url,
            headers=c.headers(api_key),
            timeout=timeout,
            transport=transport,
        )

    def close(self) -> None:
        """Close the connection pool."""
        self._http.close()

    def __enter__(self) -> Client:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # -- service --------------------------------------------------------------------

    def health(self) -> dict[str, Any]:
        """``GET /healthz``."""
        return c.as_dict(self._http.get("/healthz"))

    def ready(self) -> dict[str, Any]:
        """``GET /readyz`` (raises :class:`OverloadedError` while warming up)."""
        return c.as_dict(self._http.get("/readyz"))

    # -- patterns ---------------------------------------------------------------------

    def create_pattern(
        self,
        kind: str,
        cells: int | None = None,
        *,
        seed: int = 0,
        region: str = "cube",
        **params: Any,
    ) -> dict[str, Any]:
        """Generate a pattern on the service (same parameters, same ID); its metadata."""
        body = c.pattern_body(kind, cells, seed, region, params)
        return c.as_dict(self._http.post("/v1/patterns", json=body))

    def upload_pattern(self, data: c.FileInput) -> dict[str, Any]:
        """Upload a pattern file (``.cpat`` bytes or path); its metadata."""
        blob, _ = c.read_input(data)
        r = self._http.post("/v1/patterns", content=blob, headers={"content-type": c.PATTERN_MEDIA})
        return c.as_dict(r)

    def list_patterns(self) -> list[dict[str, Any]]:
        """Every stored pattern's metadata."""
        return list(c.as_dict(self._http.get("/v1/patterns"))["patterns"])

    def get_pattern(self, pattern_id: str) -> dict[str, Any]:
        """A pattern's metadata."""
        return c.as_dict(self._http.get(f"/v1/patterns/{pattern_id}"))

    def download_pattern(self, pattern_id: str) -> bytes:
        """A pattern's file."""
        return c.check(self._http.get(f"/v1/patterns/{pattern_id}/file")).content

    def pattern_cells(self, pattern_id: str) -> dict[str, Any]:
        """Every cell of a pattern as JSON."""
        return c.as_dict(self._http.get(f"/v1/patterns/{pattern_id}/cells"))

    # -- meshes -----------------------------------------------------------------------

    def start_mesh_upload(
        self,
        data: c.FileInput,
        *,
        name: str | None = None,
        format: str | None = None,
        max_hull_vertices: int | None = None,
    ) -> dict[str, Any]:
        """Upload a mesh file; the preparation job (``202``) without waiting."""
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
        r = self._http.post(
            "/v1/meshes",
            content=blob,
            params=params,
            headers={"content-type": c.mesh_media(filename, format)},
        )
        return c.as_dict(r)

    def wait_job(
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
            job = c.as_dict(self._http.get(f"/v1/jobs/{job_id}"))
            if progress is not None and job["progress"] != last:
                last = float(job["progress"])
                progress(last)
            if job["status"] == "succeeded":
                return job
            if job["status"] == "failed":
                raise JobFailedError(job)
            if time.monotonic() > deadline:
                raise JobTimeoutError(f"job {job_id} still {job['status']} after {timeout} s")
            time.sleep(poll)

    def upload_mesh(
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
        job = self.start_mesh_upload(
            data, name=name, format=format, max_hull_vertices=max_hull_vertices
        )
        done = self.wait_job(job["id"], progress=progress, timeout=timeout)
        return self.get_mesh(str(done["result"]["mesh_id"]))

    def get_mesh(self, mesh_id: str) -> dict[str, Any]:
        """A prepared mesh's metadata (diagnosis, repairs, decomposition)."""
        return c.as_dict(self._http.get(f"/v1/meshes/{mesh_id}"))

    def list_meshes(self) -> list[dict[str, Any]]:
        """Every prepared mesh's metadata."""
        return list(c.as_dict(self._http.get("/v1/meshes"))["meshes"])

    def download_mesh(self, mesh_id: str) -> bytes:
        """A prepared mesh's artifact."""
        return c.check(self._http.get(f"/v1/meshes/{mesh_id}/file")).content

    def delete_mesh(self, mesh_id: str) -> None:
        """Delete a prepared mesh."""
        c.check(self._http.delete(f"/v1/meshes/{mesh_id}"))

    # -- fracture ---------------------------------------------------------------------

    def fracture(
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
    ) -> FractureStream:
        """Fracture a mesh; iterate the returned stream for fragments as they arrive."""
        body = c.fracture_body(pattern, impact, direction, radius, scale, seed, options)
        return self._stream(f"/v1/meshes/{mesh_id}/fracture", body)

    def fracture_fragment(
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
    ) -> FractureStream:
        """Fracture a fragment of an earlier result again."""
        body = c.fracture_body(pattern, impact, direction, radius, scale, seed, options)
        return self._stream(f"/v1/fragments/{fragment_id}/fracture", body)

    def fracture_glb(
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
        """Fracture a mesh and get one GLB (a node per fragment, physics in extras)."""
        body = c.fracture_body(pattern, impact, direction, radius, scale, seed, options)
        r = self._http.post(f"/v1/meshes/{mesh_id}/fracture", json=body, headers={"accept": c.GLB})
        return c.check(r).content

    def _stream(self, path: str, body: dict[str, Any]) -> FractureStream:
        cm = self._http.stream("POST", path, json=body, headers={"accept": c.FRAMES})
        return FractureStream(cm)

    def get_result(self, result_id: str) -> dict[str, Any]:
        """A stored result's metadata."""
        return c.as_dict(self._http.get(f"/v1/results/{result_id}"))

    def download_result(self, result_id: str) -> bytes:
        """A stored result as one GLB."""
        return c.check(self._http.get(f"/v1/results/{result_id}/glb")).content

    def get_fragment(self, fragment_id: str) -> dict[str, Any]:
        """A stored fragment's metadata."""
        return c.as_dict(self._http.get(f"/v1/fragments/{fragment_id}"))

    def download_fragment(self, fragment_id: str) -> bytes:
        """A stored fragment as GLB."""
        return c.check(self._http.get(f"/v1/fragments/{fragment_id}/glb")).content

    # -- swap variants ------------------------------------------------------------------

    def start_variants(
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
        return c.as_dict(self._http.post(f"/v1/meshes/{mesh_id}/variants", json=body))

    def build_variants(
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
        job = self.start_variants(
            mesh_id, pattern, count, seed=seed, radius=radius, scale=scale, options=options
        )
        done = self.wait_job(job["id"], progress=progress, timeout=timeout)
        set_id = str(done["result"]["set_id"])
        sets = self.list_variants(mesh_id)["sets"]
        return next(s for s in sets if s["id"] == set_id)

    def list_variants(self, mesh_id: str) -> dict[str, Any]:
        """A mesh's variant sets and the ``current`` one."""
        return c.as_dict(self._http.get(f"/v1/meshes/{mesh_id}/variants"))

    def swap(
        self,
        mesh_id: str,
        impact: c.Vec3,
        *,
        direction: c.Vec3 | None = None,
        set_id: str | None = None,
    ) -> dict[str, Any]:
        """The best variant for an impact: ``variant_id``, ``distance``, ``transform``…"""
        body = c.swap_body(impact, direction, set_id)
        return c.as_dict(self._http.post(f"/v1/meshes/{mesh_id}/swap", json=body))

    def download_variant(self, variant_id: str) -> bytes:
        """A variant's GLB."""
        return c.check(self._http.get(f"/v1/variants/{variant_id}")).content
