"""Fracture: ``POST /v1/meshes/{id}/fracture``, ``POST /v1/fragments/{id}/fracture``, and
the results they store (``/v1/results/{id}``, ``/v1/fragments/{id}``)."""

from __future__ import annotations

import asyncio
import time
from collections.abc import AsyncIterator
from functools import partial
from typing import TYPE_CHECKING, Any

from fastapi import APIRouter, Request, Response
from starlette.responses import StreamingResponse

from cleave.api import backend, frames
from cleave.api.core import Core
from cleave.api.deps import ArtifactId, CoreDep, JsonBody, MeshId, WriteAccess
from cleave.api.errors import domain_problem
from cleave.api.http import immutable, immutable_json, immutable_loaded, negotiate
from cleave.api.schemas import FractureRequest

if TYPE_CHECKING:
    from cleave.engine import FractureRequest as EngineRequest

GLB = "model/gltf-binary"
OFFERED = [frames.MEDIA_TYPE, GLB]

router = APIRouter(tags=["fracture"])

_binary = {"schema": {"type": "string", "format": "binary"}}
FRACTURE_RESPONSES: dict[int | str, dict[str, Any]] = {
    200: {
        "description": "By `Accept`: the fragment stream (default; see the frame format in "
        "the API description) or one GLB with a node per fragment and physics in node "
        "`extras`. The `Cleave-Result` header names the stored result.",
        "content": {frames.MEDIA_TYPE: _binary, GLB: _binary},
        "headers": {"Cleave-Result": {"schema": {"type": "string"}}},
    },
    304: {"description": "not modified (GLB of a stored result, `If-None-Match`)"},
    401: {"description": "API key required"},
    404: {"description": "unknown mesh, fragment or pattern"},
    406: {"description": "`Accept` allows neither media type"},
    422: {"description": "invalid request or fracture refused"},
    503: {"description": "overloaded"},
}


def _engine_request(body: FractureRequest) -> EngineRequest:
    return backend.fracture_request(
        body.impact,
        body.direction,
        body.radius,
        body.scale,
        body.seed,
        {} if body.options is None else body.options.model_dump(exclude_none=True),
    )


@router.post(
    "/v1/meshes/{mesh_id}/fracture",
    operation_id="fractureMesh",
    summary="Fracture a prepared mesh: fragments stream back as they are made",
    response_class=Response,
    responses=FRACTURE_RESPONSES,
)
async def fracture_mesh(
    mesh_id: MeshId,
    body: FractureRequest,
    request: Request,
    core: CoreDep,
    _auth: WriteAccess,
    _json: JsonBody,
) -> Response:
    media = negotiate(request, OFFERED)
    source = core.meshes.resolve(mesh_id)
    return await _fracture(request, core, source, body, media)


@router.post(
    "/v1/fragments/{fragment_id}/fracture",
    operation_id="fractureFragment",
    summary="Fracture a fragment of an earlier result again (IDs record the parentage)",
    response_class=Response,
    responses=FRACTURE_RESPONSES,
)
async def fracture_fragment(
    fragment_id: ArtifactId,
    body: FractureRequest,
    request: Request,
    core: CoreDep,
    _auth: WriteAccess,
    _json: JsonBody,
) -> Response:
    media = negotiate(request, OFFERED)
    await core.settled_info("fragments", fragment_id)
    return await _fracture(request, core, fragment_id, body, media)


async def _fracture(
    request: Request, core: Core, source: str, body: FractureRequest, media: str
) -> Response:
    metrics = request.app.state.metrics
    core.meshes.check_lengths(source, body.scale, body.radius)  # before any work (422)
    pattern_id = await core.patterns.id_for(body.pattern)
    engine_request = _engine_request(body)
    rid = backend.result_id(source, pattern_id, engine_request)
    headers = {"Cleave-Result": rid}
    cells = core.patterns.info(pattern_id).meta.get("cells")
    await core.settle(rid)
    cached = core.store.exists("results", rid)
    if cached:
        core.retention.read(rid)
        metrics.cache_hits.inc()
    if media == GLB:
        tag = f"{rid}.glb"
        if cached:
            return await immutable_loaded(
                request, tag, partial(core.store.get, "results", rid), GLB, headers
            )
        started = time.perf_counter()

        def compute() -> bytes:
            run = core.run(source, pattern_id, engine_request)
            made = list(run)
            whole = run.result_glb()
            seconds = time.perf_counter() - started
            metrics.fractured(seconds, len(made), run.fallback)
            core.store_later(
                rid, source, pattern_id, run, made, {"total": seconds}, whole
            ).result()  # written through: the ID the response names is stored
            return whole

        return immutable(request, tag, await core.pool.run(compute), GLB, headers)

    head = {"mesh": source, "pattern": pattern_id, "result": rid, "cells": cells}
    if cached:
        count = len(core.store.info("results", rid).meta["fragments"])
        blob = core.replays.get(rid)
        if blob is None:
            stored = await asyncio.to_thread(core.stored_fragments, rid)
            blob = core.replays.put(rid, b"".join(f.frame for f in stored))

        replay = (
            frames.header(**head, fragments=count, cached=True)
            + blob
            + frames.trailer(fragments=count, cached=True, timings={})
        )
        return Response(replay, media_type=frames.MEDIA_TYPE, headers=headers)

    started = time.perf_counter()
    holder: list[backend.Run] = []

    def make() -> backend.Run:
        holder.append(core.run(source, pattern_id, engine_request))
        return holder[0]

    items = core.pool.iterate(lambda: iter(make()))
    # The first fragment is awaited before the status line: refusals (bad impact,
    # overload) are still proper problem responses; later failures become a FAIL frame.
    first: backend.FragmentOut | None
    try:
        first = await anext(items)
    except StopAsyncIteration:
        first = None
    first_at = time.perf_counter() - started
    path = request.url.path

    async def stream() -> AsyncIterator[bytes]:
        made: list[backend.FragmentOut] = []
        count = holder[0].stream.count if holder and holder[0].stream is not None else None
        yield frames.header(**head, fragments=count, cached=False)
        try:
            if first is not None:
                made.append(first)
                yield first.frame
                async for frag in items:
                    made.append(frag)
                    yield frag.frame
            total = time.perf_counter() - started
            timings = {"first_fragment": first_at, "last_fragment": total}
            metrics.fractured(total, len(made), holder[0].fallback)
            core.replays.put(rid, b"".join(f.frame for f in made))
            # written through: TAIL acknowledges a stored result (a failure is a FAIL)
            stored = core.store_later(rid, source, pattern_id, holder[0], made, timings)
            await asyncio.wrap_future(stored)
            yield frames.trailer(fragments=len(made), cached=False, timings=timings)
        except Exception as exc:
            yield frames.failure(domain_problem(exc, path))
        finally:
            await items.aclose()

    return StreamingResponse(stream(), media_type=frames.MEDIA_TYPE, headers=headers)


@router.get(
    "/v1/results/{result_id}",
    operation_id="getResult",
    summary="A stored fracture result: its request, pattern and fragment IDs",
    responses={304: {"description": "not modified"}, 404: {"description": "unknown result"}},
)
async def get_result(result_id: ArtifactId, request: Request, core: CoreDep) -> Response:
    art = await core.settled_info("results", result_id)
    return immutable_json(request, f"{art.id}.json", art.meta)


@router.get(
    "/v1/results/{result_id}/glb",
    operation_id="downloadResult",
    summary="A stored result as one GLB (a node per fragment, physics in node extras)",
    response_class=Response,
    responses={
        200: {"content": {GLB: _binary}},
        304: {"description": "not modified"},
        404: {"description": "unknown result"},
    },
)
async def download_result(result_id: ArtifactId, request: Request, core: CoreDep) -> Response:
    art = await core.settled_info("results", result_id)
    load = partial(core.store.get, "results", art.id)
    return await immutable_loaded(request, f"{art.id}.glb", load, GLB)


@router.get(
    "/v1/fragments/{fragment_id}",
    operation_id="getFragment",
    summary="A stored fragment's metadata (mass properties, hulls, bonds, parentage)",
    responses={304: {"description": "not modified"}, 404: {"description": "unknown fragment"}},
)
async def get_fragment(fragment_id: ArtifactId, request: Request, core: CoreDep) -> Response:
    art = await core.settled_info("fragments", fragment_id)
    return immutable_json(request, f"{art.id}.json", art.meta)


@router.get(
    "/v1/fragments/{fragment_id}/glb",
    operation_id="downloadFragment",
    summary="A stored fragment as GLB",
    response_class=Response,
    responses={
        200: {"content": {GLB: _binary}},
        304: {"description": "not modified"},
        404: {"description": "unknown fragment"},
    },
)
async def download_fragment(fragment_id: ArtifactId, request: Request, core: CoreDep) -> Response:
    art = await core.settled_info("fragments", fragment_id)
    load = partial(core.store.get, "fragments", art.id)
    return await immutable_loaded(request, f"{art.id}.glb", load, GLB)


def warm(core: Core) -> None:
    """Load the built-in patterns and run one fracture of the sample mesh, so the first
    request finds compiled kernels and warm caches."""
    mesh = None
    if "sample" in core.meshes.aliases:
        mesh = core.meshes.load(core.meshes.aliases["sample"])
    pattern = core.patterns.load_named().get("uniform-64")
    core.engine_info = backend.warm(mesh if pattern is not None else None, pattern)
