"""Typed FastAPI dependencies: the core, write access (API key), validated path IDs."""

from __future__ import annotations

import hmac
from typing import Annotated

from fastapi import Depends, Path, Request, Security
from fastapi.security import APIKeyHeader, HTTPAuthorizationCredentials, HTTPBearer

from cleave.api.core import Core
from cleave.api.errors import ProblemError, UnsupportedMediaTypeError

_bearer = HTTPBearer(auto_error=False, description="the service's API key as a bearer token")
_key_header = APIKeyHeader(name="X-API-Key", auto_error=False, description="the service's API key")


def get_core(request: Request) -> Core:
    """The app's :class:`Core`."""
    core: Core = request.app.state.core
    return core


CoreDep = Annotated[Core, Depends(get_core)]


def require_write(
    core: CoreDep,
    bearer: Annotated[HTTPAuthorizationCredentials | None, Security(_bearer)],
    key: Annotated[str | None, Security(_key_header)],
) -> None:
    """When an API key is configured, a write needs it (bearer token or ``X-API-Key``)."""
    expected = core.settings.api_key
    if not expected:
        return
    given = key if key is not None else (bearer.credentials if bearer is not None else None)
    if given is None:
        raise ProblemError(
            401,
            "this operation needs the API key (Authorization: Bearer <key> or X-API-Key)",
            headers={"WWW-Authenticate": 'Bearer realm="cleave"'},
        )
    if not hmac.compare_digest(given.encode(), expected.encode()):
        raise ProblemError(
            401,
            "the API key is not valid",
            headers={"WWW-Authenticate": 'Bearer realm="cleave", error="invalid_token"'},
        )


WriteAccess = Annotated[None, Depends(require_write)]


def require_json(request: Request) -> None:
    """A JSON body must be sent as ``application/json`` (415 otherwise)."""
    kind = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if kind != "application/json":
        raise UnsupportedMediaTypeError(kind, ["application/json"])


JsonBody = Annotated[None, Depends(require_json)]

ID_PATTERN = r"^[a-z]{1,8}_[0-9a-f]{8,64}$"

PatternId = Annotated[
    str, Path(pattern=r"^pat_[0-9a-f]{32}$", description="a pattern ID (content hash)")
]
MeshId = Annotated[
    str,
    Path(
        pattern=r"^([a-z]{1,8}_[0-9a-f]{8,64}|sample)$",
        description="a prepared-mesh ID (content hash), or `sample` for the sample mesh",
    ),
]
JobId = Annotated[str, Path(pattern=r"^job_[0-9a-f]{24}$", description="a job ID")]
ArtifactId = Annotated[str, Path(pattern=ID_PATTERN, description="an ID (content hash)")]
