"""Request building and response checking shared by the sync and async clients."""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypedDict, TypeVar, cast

import httpx

from cleave_client._errors import APIError, CleaveClientError, error_for
from cleave_client._openapi import (
    FractureOptions,
    FractureRequest,
    JobInfo,
    PatternParams,
    VariantRequest,
)

Vec3 = Sequence[float]
#: A pattern ID, a built-in pattern name (``"uniform-200"``), or generator parameters.
PatternRef = str | PatternParams
FileInput = bytes | str | os.PathLike[str]
#: Job progress, a fraction in [0, 1], reported on every change.
Progress = Callable[[float], None]
Model = TypeVar("Model")

FRAMES = "application/vnd.cleave.fragments"
GLB = "model/gltf-binary"
PATTERN_MEDIA = "application/vnd.cleave.pattern"

MESH_MEDIA = {
    "obj": "model/obj",
    "stl": "model/stl",
    "ply": "model/ply",
    "glb": "model/gltf-binary",
    "gltf": "model/gltf+json",
}


def headers(api_key: str | None) -> dict[str, str]:
    """Default headers (the API key, when given)."""
    return {"X-API-Key": api_key} if api_key else {}


def read_input(data: FileInput) -> tuple[bytes, str | None]:
    """Bytes of a file argument and its name (for the format)."""
    if isinstance(data, bytes):
        return data, None
    path = Path(data)
    return path.read_bytes(), path.name


def mesh_media(name: str | None, fmt: str | None) -> str:
    """The upload media type for a file name or explicit format."""
    key = fmt or (name.rsplit(".", 1)[-1].lower() if name and "." in name else None)
    return MESH_MEDIA.get(key or "", "application/octet-stream")


def upload_params(
    name: str | None, fmt: str | None, max_hull_vertices: int | None
) -> dict[str, str | int]:
    """The query parameters of a mesh upload (those given)."""
    given = (("name", name), ("format", fmt), ("max_hull_vertices", max_hull_vertices))
    return {k: v for k, v in given if v is not None}


class VariantArgs(TypedDict, total=False):
    """The optional keyword arguments of a variant-set build (``start_variants``,
    ``build_variants``); each omitted one takes the service's default."""

    #: seed of the site sampling and of the fractures (0)
    seed: int
    #: local fracture radius (default: the whole mesh breaks)
    radius: float | None
    #: the pattern's half-size in mesh units (default from the mesh size)
    scale: float | None
    #: engine output options
    options: FractureOptions | None


class FractureArgs(VariantArgs, total=False):
    """The optional keyword arguments of a fracture (``fracture``, ``fracture_fragment``,
    ``fracture_glb``): those of a variant set and the impact ``direction``."""

    #: impact direction, into the object (default: the inward normal)
    direction: Vec3 | None


def _vec(v: Vec3) -> list[float]:
    return [float(x) for x in v]


def _shared(body: FractureRequest | VariantRequest, args: VariantArgs) -> None:
    """Add the arguments both requests take (those given) to ``body``."""
    radius, scale, options = args.get("radius"), args.get("scale"), args.get("options")
    if radius is not None:
        body["radius"] = float(radius)
    if scale is not None:
        body["scale"] = float(scale)
    if options:
        body["options"] = options


def fracture_body(pattern: PatternRef, impact: Vec3, args: FractureArgs) -> FractureRequest:
    """The JSON body of a fracture request."""
    body: FractureRequest = {
        "pattern": pattern,
        "impact": _vec(impact),
        "seed": args.get("seed", 0),
    }
    direction = args.get("direction")
    if direction is not None:
        body["direction"] = _vec(direction)
    _shared(body, args)
    return body


def variants_body(pattern: PatternRef, count: int, args: VariantArgs) -> VariantRequest:
    """The JSON body of a variant-set build request."""
    body: VariantRequest = {"pattern": pattern, "count": count, "seed": args.get("seed", 0)}
    _shared(body, args)
    return body


def swap_body(impact: Vec3, direction: Vec3 | None, set_id: str | None) -> dict[str, Any]:
    """The JSON body of a swap lookup."""
    body: dict[str, Any] = {"impact": _vec(impact)}
    if direction is not None:
        body["direction"] = _vec(direction)
    if set_id is not None:
        body["set"] = set_id
    return body


def pattern_body(
    kind: str, cells: int | None, seed: int, region: str, params: dict[str, Any]
) -> dict[str, Any]:
    """The JSON body of a pattern generation request."""
    body: dict[str, Any] = {"kind": kind, "seed": seed, "region": region, **params}
    if cells is not None:
        body["cells"] = cells
    return body


def problem_of(response: httpx.Response) -> APIError:
    """The exception for an error response (its body already read)."""
    try:
        problem = response.json()
    except (ValueError, json.JSONDecodeError):
        problem = None
    if not isinstance(problem, dict):
        problem = {
            "type": "about:blank",
            "title": response.reason_phrase,
            "status": response.status_code,
            "detail": response.text[:500],
        }
    return error_for(response.status_code, problem, dict(response.headers))


def check(response: httpx.Response) -> httpx.Response:
    """``response`` if it succeeded (2xx/304); else raise its problem."""
    if response.status_code >= 400:
        raise problem_of(response)
    return response


def parse(response: httpx.Response, model: type[Model]) -> Model:
    """A JSON object response as ``model`` (a TypedDict): checked to be an object with
    the model's required keys."""
    data = check(response).json()
    if not isinstance(data, dict):
        raise CleaveClientError(f"expected a JSON object from {response.request.url}")
    missing = sorted(getattr(model, "__required_keys__", frozenset()) - data.keys())
    if missing:
        name = getattr(model, "__name__", "object")
        raise CleaveClientError(f"{response.request.url}: not a {name}, it lacks {missing}")
    return cast(Model, data)


def job_result(job: JobInfo, key: str) -> str:
    """An ID from a succeeded job's ``result`` (``mesh_id``, ``set_id``)."""
    result = job["result"] or {}
    if key not in result:
        raise CleaveClientError(f"job {job['id']} succeeded without a {key}")
    return str(result[key])
