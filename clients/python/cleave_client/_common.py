"""Request building and response checking shared by the sync and async clients."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import httpx

from cleave_client._errors import APIError, error_for

Vec3 = Sequence[float]
PatternRef = str | dict[str, Any]
FileInput = bytes | str | os.PathLike[str]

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


def fracture_body(
    pattern: PatternRef,
    impact: Vec3,
    direction: Vec3 | None,
    radius: float | None,
    scale: float | None,
    seed: int,
    options: dict[str, Any] | None,
) -> dict[str, Any]:
    """The JSON body of a fracture request."""
    body: dict[str, Any] = {
        "pattern": pattern,
        "impact": [float(v) for v in impact],
        "seed": seed,
    }
    if direction is not None:
        body["direction"] = [float(v) for v in direction]
    if radius is not None:
        body["radius"] = float(radius)
    if scale is not None:
        body["scale"] = float(scale)
    if options:
        body["options"] = options
    return body


def variants_body(
    pattern: PatternRef,
    count: int,
    seed: int,
    radius: float | None,
    scale: float | None,
    options: dict[str, Any] | None,
) -> dict[str, Any]:
    """The JSON body of a variant-set build request."""
    body: dict[str, Any] = {"pattern": pattern, "count": count, "seed": seed}
    if radius is not None:
        body["radius"] = float(radius)
    if scale is not None:
        body["scale"] = float(scale)
    if options:
        body["options"] = options
    return body


def swap_body(impact: Vec3, direction: Vec3 | None, set_id: str | None) -> dict[str, Any]:
    """The JSON body of a swap lookup."""
    body: dict[str, Any] = {"impact": [float(v) for v in impact]}
    if direction is not None:
        body["direction"] = [float(v) for v in direction]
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


def as_dict(response: httpx.Response) -> dict[str, Any]:
    """A JSON object response."""
    data = check(response).json()
    if not isinstance(data, dict):
        raise TypeError(f"expected a JSON object from {response.request.url}")
    return data
