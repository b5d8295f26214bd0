"""``/v1/patterns``: create from generator parameters, upload a file, list, get, cells."""

from __future__ import annotations

import asyncio
from functools import partial
from typing import Any

from fastapi import APIRouter, Request, Response
from pydantic import TypeAdapter, ValidationError
from starlette.responses import JSONResponse

import cleave_patterns as cp
from cleave.api.deps import CoreDep, PatternId, WriteAccess
from cleave.api.errors import ProblemError, UnsupportedMediaTypeError
from cleave.api.http import immutable, immutable_json, immutable_loaded, media_type, read_body
from cleave.api.schemas import PatternInfo, PatternList, PatternParams, pattern_spec_args
from cleave_patterns.export import cells_json

PATTERN_MEDIA = "application/vnd.cleave.pattern"
JSON = "application/json"

router = APIRouter(prefix="/v1/patterns", tags=["patterns"])

_params: TypeAdapter[Any] = TypeAdapter(PatternParams)

CREATE_BODY: dict[str, Any] = {
    "requestBody": {
        "required": True,
        "description": "generator parameters (JSON), or a pattern file (`.cpat`)",
        "content": {
            JSON: {"schema": {"$ref": "#/components/schemas/PatternParams"}},
            PATTERN_MEDIA: {"schema": {"type": "string", "format": "binary"}},
        },
    }
}

ERRORS: dict[int | str, dict[str, Any]] = {
    400: {"description": "malformed JSON"},
    401: {"description": "API key required"},
    413: {"description": "body over the limit"},
    415: {"description": "neither JSON nor a pattern file"},
    422: {"description": "invalid parameters or pattern file"},
    503: {"description": "overloaded; retry after `Retry-After` seconds"},
}


def _info(meta: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in meta.items() if k != "spec_key"}


@router.post(
    "",
    operation_id="createPattern",
    summary="Create a pattern from generator parameters, or upload a pattern file",
    status_code=201,
    response_model=PatternInfo,
    responses={**ERRORS, 200: {"model": PatternInfo, "description": "already stored"}},
    openapi_extra=CREATE_BODY,
)
async def create_pattern(request: Request, core: CoreDep, _auth: WriteAccess) -> Response:
    """Same parameters (or the same file) always give the same ID. ``201`` with
    ``Location`` when new, ``200`` when the pattern was already stored."""
    kind = media_type(request)
    if kind not in (JSON, PATTERN_MEDIA):
        raise UnsupportedMediaTypeError(kind, [JSON, PATTERN_MEDIA])
    body = await read_body(request, core.settings.max_body_bytes)
    if kind == PATTERN_MEDIA:
        result = await core.pool.run(core.patterns.upload, body)
    else:
        try:
            params = _params.validate_json(body)
        except ValidationError as exc:
            errors = exc.errors(include_url=False)
            bad_json = any(e["type"] == "json_invalid" for e in errors)
            first = errors[0] if errors else {"loc": (), "msg": "invalid"}
            where = ".".join(str(p) for p in ("body", *first["loc"]))
            items = [
                {"location": ".".join(str(p) for p in ("body", *e["loc"])), "message": e["msg"]}
                for e in errors
            ]
            raise ProblemError(
                400 if bad_json else 422, f"{where}: {first['msg']}", errors=items
            ) from None
        kind_name, cells, seed, region, extra = pattern_spec_args(params)
        spec = cp.PatternSpec.create(kind_name, cells, seed, region, **extra)
        # off the event loop: a spec over the limit that this process does not know is
        # looked up in the store (another replica may have made it)
        await asyncio.to_thread(core.patterns.check_size, spec)
        result = await core.pool.run(core.patterns.create, spec)
    art = result.artifact
    return JSONResponse(
        _info(art.meta),
        status_code=201 if result.created else 200,
        headers={"Location": f"/v1/patterns/{art.id}", "ETag": f'"{art.id}.json"'},
    )


@router.get(
    "",
    operation_id="listPatterns",
    summary="List the stored patterns (built-ins carry their library name)",
    response_model=PatternList,
)
async def list_patterns(core: CoreDep) -> dict[str, Any]:
    return {"patterns": [_info(a.meta) for a in core.patterns.stored()]}


@router.get(
    "/{pattern_id}",
    operation_id="getPattern",
    summary="A pattern's metadata",
    response_model=PatternInfo,
    responses={304: {"description": "not modified"}, 404: {"description": "unknown pattern"}},
)
async def get_pattern(pattern_id: PatternId, request: Request, core: CoreDep) -> Response:
    art = core.patterns.info(pattern_id)
    return immutable_json(request, f"{art.id}.json", _info(art.meta))


@router.get(
    "/{pattern_id}/file",
    operation_id="downloadPattern",
    summary="Download the pattern file (.cpat)",
    response_class=Response,
    responses={
        200: {"content": {PATTERN_MEDIA: {"schema": {"type": "string", "format": "binary"}}}},
        304: {"description": "not modified"},
        404: {"description": "unknown pattern"},
    },
)
async def download_pattern(pattern_id: PatternId, request: Request, core: CoreDep) -> Response:
    art = core.patterns.info(pattern_id)
    tag = f"{art.id}.cpat"
    return await immutable_loaded(
        request,
        tag,
        partial(core.patterns.file, art.id),
        PATTERN_MEDIA,
        {"Content-Disposition": f'attachment; filename="{art.id}.cpat"'},
    )


@router.get(
    "/{pattern_id}/cells",
    operation_id="getPatternCells",
    summary="Every cell of the pattern as JSON (sites, vertices, faces, planes, bonds)",
    responses={
        200: {"content": {JSON: {"schema": {"$ref": "#/components/schemas/PatternCells"}}}},
        304: {"description": "not modified"},
        404: {"description": "unknown pattern"},
        503: {"description": "overloaded"},
    },
    response_class=Response,
)
async def get_pattern_cells(pattern_id: PatternId, request: Request, core: CoreDep) -> Response:
    art = core.patterns.info(pattern_id)
    tag = f"{art.id}.cells"
    probe = immutable(request, tag, b"", JSON)
    if probe.status_code == 304:
        return probe

    def build() -> dict[str, Any]:
        return cells_json(core.patterns.load(art.id))

    return immutable_json(request, tag, await core.pool.run(build))
