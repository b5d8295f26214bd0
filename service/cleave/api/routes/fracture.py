"""Fracture: ``POST /v1/meshes/{id}/fracture``, ``POST /v1/fragments/{id}/fracture``, and
the results they store (``/v1/results/{id}``, ``/v1/fragments/{id}``)."""

from __future__ import annotations

from functools import partial
from typing import TYPE_CHECKING, Any

from fastapi import APIRouter, Request, Response
from starlette.responses import StreamingResponse

from cleave.api import backend, frames
from cleave.api.core import Core
from cleave.api.deps import ArtifactId, CoreDep, JsonBody, MeshId, WriteAccess
from cleave.api.http import accepts_with, immutable, immutable_json, immutable_loaded, negotiate
from cleave.api.schemas import FractureRequest

if TYPE_CHECKING:
    from cleave.engine import FractureRequest as EngineRequest

GLB = "model/gltf-binary"
OFFERED = [frames.MEDIA_TYPE, GLB]
#: The ``Accept`` parameter asking for the compact GLB (``options.compact``).
MESHOPT = "compression=meshopt"

router = APIRouter(tags=["fracture"])

_binary = {"schema": {"type": "string", "format": "binary"}}
FRACTURE_RESPONSES: dict[int | str, dict[str, Any]] = {
    200: {
        "description": "By `Accept`: the fragment stream (default; see the frame format in "
        "the API description) or one GLB with a node per fragment and physics in node "
        "`extras`; `model/gltf-binary; compression=meshopt` (or `options.compact`): the "
        "compact GLB, a result of its own. The `Cleave-Result` header names the stored result.",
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


def _engine_request(body: FractureRequest, compact: bool = False) -> EngineRequest:
    options = {} if body.options is None else body.options.model_dump(exclude_none=True)
    if compact:
        options["compact"] = True
    return backend.fracture_request(
        body.impact, body.direction, body.radius, body.scale, body.seed, options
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
    await core.results.settled_info("fragments", fragment_id)
    return await _fracture(request, core, fragment_id, body, media)


async def _fracture(
    request: Request, core: Core, source: str, body: FractureRequest, media: str
) -> Response:
    core.meshes.check_lengths(source, body.scale, body.radius)  # before any work (422)
    pattern_id = await core.patterns.id_for(body.pattern)
    compact = media == GLB and accepts_with(request, GLB, MESHOPT)
    fracture = core.results.fracture(source, pattern_id, _engine_request(body, compact))
    headers = {"Cleave-Result": fracture.id}
    cached = await fracture.cached()
    if media == GLB:
        tag = f"{fracture.id}.glb"
        if cached:
            return await immutable_loaded(request, tag, fracture.stored_glb, GLB, headers)
        return immutable(request, tag, await fracture.compute_glb(), GLB, headers)
    if cached:
        return Response(await fracture.replay(), media_type=frames.MEDIA_TYPE, headers=headers)
    # The first fragment is awaited before the status line: refusals (bad impact,
    # overload) are still proper problem responses; later failures become a FAIL frame.
    stream = await fracture.start_stream(request.url.path)
    return StreamingResponse(stream, media_type=frames.MEDIA_TYPE, headers=headers)


@router.get(
    "/v1/results/{result_id}",
    operation_id="getResult",
    summary="A stored fracture result: its request, pattern and fragment IDs",
    responses={304: {"description": "not modified"}, 404: {"description": "unknown result"}},
)
async def get_result(result_id: ArtifactId, request: Request, core: CoreDep) -> Response:
    art = await core.results.settled_info("results", result_id)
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
    art = await core.results.settled_info("results", result_id)
    load = partial(core.results.glb, "results", art.id)
    return await immutable_loaded(request, f"{art.id}.glb", load, GLB)


@router.get(
    "/v1/fragments/{fragment_id}",
    operation_id="getFragment",
    summary="A stored fragment's metadata (mass properties, hulls, bonds, parentage)",
    responses={304: {"description": "not modified"}, 404: {"description": "unknown fragment"}},
)
async def get_fragment(fragment_id: ArtifactId, request: Request, core: CoreDep) -> Response:
    art = await core.results.settled_info("fragments", fragment_id)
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
    art = await core.results.settled_info("fragments", fragment_id)
    load = partial(core.results.glb, "fragments", art.id)
    return await immutable_loaded(request, f"{art.id}.glb", load, GLB)
