"""Swap variants: ``/v1/meshes/{id}/variants`` (build, list), ``/v1/meshes/{id}/swap``
(the best variant for an impact) and ``/v1/variants/{id}`` (a variant's GLB)."""

from __future__ import annotations

from functools import partial
from typing import Annotated, Any

import orjson
from fastapi import APIRouter, Depends, Path, Request, Response
from fastapi.exceptions import RequestValidationError
from pydantic import BaseModel, Field, ValidationError
from starlette.responses import JSONResponse

from cleave.api.deps import CoreDep, JsonBody, MeshId, WriteAccess, get_core, require_json
from cleave.api.http import immutable_loaded
from cleave.api.schemas import (
    MAX_COORD,
    MIN_LENGTH,
    STRICT,
    FractureOptions,
    JobInfo,
    PatternParams,
    Vec3,
)
from cleave.api.variant_sets import VariantSets
from cleave.errors import NotFoundError

GLB = "model/gltf-binary"
router = APIRouter(tags=["variants"])

VariantId = Annotated[
    str, Path(pattern=r"^var_[0-9a-f]{32}$", description="a variant ID (hash of its GLB)")
]


def get_sets(request: Request, core: CoreDep) -> VariantSets:
    """The app's variant sets (made on first use, bound to the app's core)."""
    sets: VariantSets | None = getattr(request.app.state, "variant_sets", None)
    if sets is None or sets.core is not core:
        sets = VariantSets(core)
        request.app.state.variant_sets = sets
    return sets


SetsDep = Annotated[VariantSets, Depends(get_sets)]


class VariantRequest(BaseModel):
    """Build a variant set: which pattern, how many impact sites, engine options."""

    model_config = STRICT

    pattern: Annotated[
        str | PatternParams,
        Field(description="a pattern ID, a built-in name, or inline generator parameters"),
    ]
    count: Annotated[int, Field(strict=True, ge=1, le=256)] = Field(
        description="number of variants (impact sites), 1-256"
    )
    seed: Annotated[int, Field(strict=True, ge=0, le=2**53 - 1)] = Field(
        0, description="seed of the site sampling and of the fractures"
    )
    radius: Annotated[float | None, Field(strict=True, ge=MIN_LENGTH, le=MAX_COORD)] = Field(
        None, description="local fracture radius (default: the whole mesh breaks)"
    )
    scale: Annotated[float | None, Field(strict=True, ge=MIN_LENGTH, le=MAX_COORD)] = Field(
        None, description="the pattern's half-size in mesh units (default from the mesh size)"
    )
    options: FractureOptions | None = None


class SwapRequest(BaseModel):
    """A reported impact."""

    model_config = STRICT

    impact: Vec3 = Field(description="the impact point, in mesh coordinates")
    direction: Vec3 | None = Field(None, description="impact direction (shapes `transform`)")
    set: str | None = Field(
        None, pattern=r"^vset_[0-9a-f]{32}$", description="a variant set (default: the newest)"
    )


class VariantEntry(BaseModel):
    index: int
    id: str
    site: list[float]
    normal: list[float]
    fragments: int
    triangles: int
    bytes: int


class VariantSetInfo(BaseModel):
    """A variant set's manifest."""

    format: str
    format_version: int
    id: str
    mesh_id: str
    pattern_id: str
    seed: int
    radius: float | None
    scale: float | None
    options: dict[str, Any]
    count: int
    variants: list[VariantEntry]


class VariantSetList(BaseModel):
    mesh_id: str
    current: str = Field(description="the set swaps use by default (built last)")
    sets: list[VariantSetInfo]


class SwapAnswer(BaseModel):
    """The variant whose impact site is nearest to the reported impact."""

    set_id: str
    index: int
    variant_id: str
    href: str = Field(description="where to download the variant's GLB")
    site: list[float]
    normal: list[float]
    distance: float = Field(description="from the impact to the variant's site (mesh units)")
    transform: list[list[float]] = Field(
        description="4x4 rigid motion taking the variant's impact frame onto the reported one"
    )


@router.post(
    "/v1/meshes/{mesh_id}/swap",
    operation_id="swapVariant",
    summary="The best variant for an impact: nearest site, distance, frame transform",
    response_model=SwapAnswer,
    responses={
        401: {"description": "API key required"},
        404: {"description": "unknown mesh or set, or no variant set yet"},
        415: {"description": "the body is not application/json"},
    },
    openapi_extra={
        # Checked by the API-key middleware (before the body is read), like every POST.
        "security": [{"HTTPBearer": []}, {"APIKeyHeader": []}],
        "requestBody": {
            "required": True,
            "content": {"application/json": {"schema": SwapRequest.model_json_schema()}},
        },
    },
)
async def swap(mesh_id: MeshId, request: Request) -> Response:
    # Called on every hit in a game: no dependency injection, a hand-read body and orjson
    # keep the per-request overhead close to the cheapest route's (``cleave-bench swap``);
    # it is the router's first route, so the fewest routes are tried before it.
    core = get_core(request)
    require_json(request)
    try:
        body = SwapRequest.model_validate_json(await request.body())
    except ValidationError as exc:
        raise RequestValidationError(
            [{**e, "loc": ("body", *e["loc"])} for e in exc.errors(include_url=False)]
        ) from None
    mid = core.meshes.resolve(mesh_id)
    sid, index = get_sets(request, core).index(mid, body.set)
    answer = index.pick(body.impact, body.direction).to_json()
    answer["set_id"] = sid
    answer["href"] = f"/v1/variants/{answer['variant_id']}"
    return Response(orjson.dumps(answer), media_type="application/json")


@router.post(
    "/v1/meshes/{mesh_id}/variants",
    operation_id="buildVariants",
    summary="Build a set of swap variants (a job): fractures at sites spread over the mesh",
    status_code=202,
    response_model=JobInfo,
    responses={
        202: {
            "description": "build started; `Location` is the job",
            "headers": {"Location": {"schema": {"type": "string"}}},
        },
        401: {"description": "API key required"},
        404: {"description": "unknown mesh or pattern"},
        503: {"description": "overloaded"},
    },
)
async def build_variants(
    mesh_id: MeshId,
    body: VariantRequest,
    core: CoreDep,
    sets: SetsDep,
    _auth: WriteAccess,
    _json: JsonBody,
) -> Response:
    mid = core.meshes.resolve(mesh_id)
    core.meshes.check_lengths(mid, body.scale, body.radius)  # before any work (422)
    pid = await core.patterns.id_for(body.pattern)
    opts = {} if body.options is None else body.options.model_dump(exclude_none=True)
    job = sets.start_build(mid, pid, body.count, body.seed, body.radius, body.scale, opts)
    return JSONResponse(job.to_json(), status_code=202, headers={"Location": f"/v1/jobs/{job.id}"})


@router.get(
    "/v1/meshes/{mesh_id}/variants",
    operation_id="listVariants",
    summary="The variant sets of a mesh: sites, normals, IDs",
    response_model=VariantSetList,
    responses={404: {"description": "unknown mesh, or no variant set yet"}},
)
async def list_variants(mesh_id: MeshId, core: CoreDep, sets: SetsDep) -> dict[str, Any]:
    mid = core.meshes.resolve(mesh_id)
    current = sets.current_set(mid)
    return {
        "mesh_id": mid,
        "current": current,
        "sets": [sets.manifest(a.id) for a in sets.sets(mid)],
    }


@router.get(
    "/v1/variants/{variant_id}",
    operation_id="getVariant",
    summary="A variant's fragments as one GLB (a node per fragment, physics in extras)",
    response_class=Response,
    responses={
        200: {"content": {GLB: {"schema": {"type": "string", "format": "binary"}}}},
        304: {"description": "not modified"},
        404: {"description": "unknown variant"},
    },
)
async def get_variant(variant_id: VariantId, request: Request, core: CoreDep) -> Response:
    info = core.store.info("variants", variant_id)
    if info.meta.get("type") != "variant":
        raise NotFoundError(f"{variant_id} is not a variant")
    load = partial(core.store.get, "variants", variant_id)
    return await immutable_loaded(request, f"{variant_id}.glb", load, GLB)
