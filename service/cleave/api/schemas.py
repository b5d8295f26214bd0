"""Request and response models (pydantic). The pattern request schema is built from the
generator parameter table (``cleave_patterns.params.PARAMS``), so the API, the CLI and
the library accept exactly the same parameters.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, create_model

from cleave_patterns.params import KIND_HELP, KINDS, MAX_CELLS, PARAMS, ParamSpec

#: Service bounds on lengths and coordinates (mesh units): generous for any asset, and
#: far from floating-point overflow in the engine's arithmetic.
MAX_COORD = 1e9
MIN_LENGTH = 1e-9
#: Numbers in request JSON are strict: a boolean or a string is never coerced to one
#: (an integer is a number); NaN and infinities are refused (``allow_inf_nan``).
_Coord = Annotated[float, Field(strict=True, ge=-MAX_COORD, le=MAX_COORD)]
Vec3 = tuple[_Coord, _Coord, _Coord]

STRICT = ConfigDict(extra="forbid", allow_inf_nan=False)

#: Seeds over HTTP stay within the integers every JSON parser represents exactly.
MAX_SEED = 2**53 - 1

_Unit = Annotated[float, Field(strict=True, ge=0.0, le=1.0)]
Rgba = Annotated[list[_Unit], Field(min_length=3, max_length=4)]

#: Longest base64 interior texture (4 MiB decoded; the engine checks the decoded size).
MAX_TEXTURE_BASE64 = 4 * (4 * 1024 * 1024 // 3 + 1)

#: Largest JSON request body: a fracture with the largest interior texture, and room to
#: spare (pattern parameters with the service's most generated cells are ~0.5 MB).
MAX_JSON_BYTES = MAX_TEXTURE_BASE64 + 2 * 1024 * 1024


def _field_type(spec: ParamSpec) -> tuple[Any, Any]:
    bounds: dict[str, Any] = {}
    if spec.low is not None:
        bounds["ge"] = spec.low
    if spec.high is not None:
        bounds["le"] = spec.high
    if spec.type == "int":
        return Annotated[int, Field(strict=True, **bounds)], spec.default
    if spec.type == "float":
        return Annotated[float, Field(strict=True, **bounds)], float(spec.default)
    if spec.type == "bool":
        return Annotated[bool, Field(strict=True)], spec.default
    if spec.type == "vec3":
        c = Annotated[float, Field(strict=True, **bounds)]
        return tuple[c, c, c], tuple(spec.default)
    if spec.type == "ivec3":
        i = Annotated[int, Field(strict=True, **bounds)]
        return tuple[i, i, i] | None, None
    if spec.type == "points":
        p = Annotated[float, Field(strict=True, ge=-1.0, le=1.0)]
        return Annotated[list[tuple[p, p, p]], Field(min_length=1, max_length=MAX_CELLS)], ...
    raise AssertionError(spec.type)  # pragma: no cover


def _kind_model(kind: str) -> type[BaseModel]:
    fields: dict[str, Any] = {
        "kind": (Literal[kind], ...),
        "cells": (
            Annotated[int | None, Field(strict=True, ge=1, le=MAX_CELLS)],
            None if kind == "points" else ...,
        ),
        "seed": (Annotated[int, Field(strict=True, ge=0, le=MAX_SEED)], 0),
        "region": (Literal["cube", "sphere"], "cube"),
    }
    for spec in PARAMS[kind]:
        annotation, default = _field_type(spec)
        fields[spec.name] = (
            annotation,
            Field(default, description=spec.help) if default is not ... else Field(...),
        )
    name = "".join(part.capitalize() for part in kind.split("_")) + "PatternParams"
    model: type[BaseModel] = create_model(
        name, __config__=STRICT, __doc__=KIND_HELP[kind], **fields
    )
    return model


KIND_MODELS: dict[str, type[BaseModel]] = {kind: _kind_model(kind) for kind in KINDS}

#: Generator parameters: ``kind`` selects the model; kind options sit beside it.
_PATTERN_PARAMS: Any = Annotated[
    Union[tuple(KIND_MODELS.values())],  # noqa: UP007
    Field(discriminator="kind"),
]
if TYPE_CHECKING:
    PatternParams = BaseModel
else:
    PatternParams = _PATTERN_PARAMS


def pattern_spec_args(params: BaseModel) -> tuple[str, int | None, int, str, dict[str, Any]]:
    """``(kind, cells, seed, region, kind_params)`` for ``PatternSpec.create``."""
    data = params.model_dump()
    kind = data.pop("kind")
    cells = data.pop("cells")
    seed = data.pop("seed")
    region = data.pop("region")
    return kind, cells, seed, region, data


class Problem(BaseModel):
    """An RFC 9457 problem object (``application/problem+json``)."""

    model_config = ConfigDict(extra="allow")

    type: str = Field(description="problem type URI (urn:cleave:problem:<slug>)")
    title: str
    status: int
    detail: str = Field(description="what exactly went wrong, in one line")
    instance: str | None = Field(None, description="the request path")


class CellVolume(BaseModel):
    min: float
    mean: float
    max: float


class PatternInfo(BaseModel):
    """A stored pattern's metadata."""

    model_config = ConfigDict(extra="allow")

    id: str
    kind: str
    cells: int
    seed: int
    region: Any
    params: dict[str, Any]
    volume_total: float
    region_volume: float
    faces: int
    bonds: int
    cell_volume: CellVolume
    format_version: int
    generator_version: int
    bytes: int
    name: str | None = Field(None, description="the built-in library name, if any")


class PatternList(BaseModel):
    patterns: list[PatternInfo]


class PatternCells(BaseModel):
    """Every cell of a pattern (``cleave pattern export``)."""

    model_config = ConfigDict(extra="allow")

    id: str
    kind: str
    region: Any
    frame: str
    cells: list[dict[str, Any]]
    bonds: list[dict[str, Any]]


class JobInfo(BaseModel):
    """A background job (mesh preparation)."""

    id: str
    kind: str
    status: Literal["queued", "running", "succeeded", "failed"]
    progress: float = Field(ge=0.0, le=1.0)
    stage: str
    created: float
    started: float | None
    finished: float | None
    result: dict[str, Any] | None = Field(description="on success: mesh_id and the mesh's location")
    error: dict[str, Any] | None = Field(description="on failure: the problem object")


class MeshInfo(BaseModel):
    """A prepared mesh: identity, diagnosis and what preparation did."""

    model_config = ConfigDict(extra="allow")

    id: str
    status: Literal["ready"]
    name: str | None = None
    bytes: int
    source: dict[str, Any]
    diagnosis: dict[str, Any]
    repairs: list[str]
    decomposition: dict[str, Any]
    volume: float
    bounds: list[list[float]]
    triangles: int


class MeshList(BaseModel):
    meshes: list[MeshInfo]


class Health(BaseModel):
    status: Literal["ok"]


class Ready(BaseModel):
    status: Literal["ready"]
    workers: int
    queued: int
    engine: dict[str, Any]


class FractureOptions(BaseModel):
    """Engine output options; each omitted field takes the engine's default."""

    model_config = STRICT

    density: Annotated[float | None, Field(strict=True, ge=1e-9, le=1e12)] = Field(
        None, description="mass per unit volume (default 1000)"
    )
    min_volume: Annotated[float | None, Field(strict=True, ge=0.0, le=1.0)] = Field(
        None, description="islands below this fraction of the volume are merged (1e-5)"
    )
    interior_uv_scale: Annotated[float | None, Field(strict=True, ge=MIN_LENGTH, le=MAX_COORD)] = (
        Field(None, description="mesh units per UV unit on cut faces (1)")
    )
    hull_vertices: Annotated[int | None, Field(strict=True, ge=4, le=255)] = Field(
        None, description="vertex budget of each collision shape (64)"
    )
    max_hulls: Annotated[int | None, Field(strict=True, ge=1, le=256)] = Field(
        None,
        description="most convex collision shapes per fragment (128); more merge, cheapest first",
    )
    speed: Annotated[float | None, Field(strict=True, ge=0.0, le=1e6)] = Field(
        None, description="initial speed at the impact point, mesh units/s (5)"
    )
    falloff: Annotated[float | None, Field(strict=True, ge=MIN_LENGTH, le=MAX_COORD)] = Field(
        None, description="distance at which the speed halves (default: the pattern scale)"
    )
    spread: Annotated[float | None, Field(strict=True, ge=0.0, le=1.0)] = Field(
        None, description="0: along the impact direction, 1: radially (0.5)"
    )
    spin: Annotated[float | None, Field(strict=True, ge=0.0, le=1e3)] = Field(
        None, description="factor on the angular velocity (1)"
    )
    kernel: Literal["auto", "manifold"] | None = Field(
        None, description="auto: fast kernel, verified, else manifold3d"
    )
    interior_name: Annotated[
        str | None, Field(min_length=1, max_length=100, pattern=r"^[^\x00-\x1f\x7f]+$")
    ] = Field(None, description="name of the cut faces' material (cleave:interior)")
    interior_colour: Rgba | None = Field(
        None,
        description="base colour of the cut faces, linear RGB or RGBA in [0, 1] (default: "
        "the mesh's material named cleave:interior, else 0.55, 0.35, 0.25)",
    )
    interior_texture: Annotated[str | None, Field(max_length=MAX_TEXTURE_BASE64)] = Field(
        None,
        description="base-colour texture of the cut faces: a PNG or JPEG, base64 "
        "(at most 4 MiB decoded), mapped by their planar UVs (interior_uv_scale)",
    )
    compact: bool | None = Field(
        None,
        description="GLBs (the result's and each fragment's) quantized and meshopt-compressed "
        "(KHR_mesh_quantization, EXT_meshopt_compression; a decoder is needed, e.g. three.js "
        "with MeshoptDecoder); its own result ID. `Accept: model/gltf-binary; "
        "compression=meshopt` sets it too (false)",
    )


class FractureRequest(BaseModel):
    """A fracture: which pattern, where it hits, and output options."""

    model_config = STRICT

    pattern: Annotated[
        str | PatternParams,
        Field(
            description="a pattern ID (pat_…), a built-in pattern name (e.g. uniform-200), "
            "or inline generator parameters"
        ),
    ]
    impact: Vec3 = Field(description="the impact point, in mesh coordinates")
    direction: Vec3 | None = Field(
        None, description="impact direction (into the object); default: the inward normal"
    )
    radius: Annotated[float | None, Field(strict=True, ge=MIN_LENGTH, le=MAX_COORD)] = Field(
        None, description="only cells within this distance of the impact break"
    )
    scale: Annotated[float | None, Field(strict=True, ge=MIN_LENGTH, le=MAX_COORD)] = Field(
        None, description="the pattern's half-size in mesh units; default from the mesh size"
    )
    seed: Annotated[int, Field(strict=True, ge=0, le=MAX_SEED)] = Field(
        0, description="draws the pattern's spin about the impact axis"
    )
    options: FractureOptions | None = Field(None, description="engine output options")
