"""Typed FastAPI dependencies: the core, write access (API key), validated path IDs."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Path, Request, Security
from fastapi.security import APIKeyHeader, HTTPAuthorizationCredentials, HTTPBearer

from cleave.api.auth import credential_problem
from cleave.api.core import Core
from cleave.api.errors import UnsupportedMediaTypeError

_bearer = HTTPBearer(auto_error=False, description="the service's API key as a bearer token")
_key_header = APIKeyHeader(name="X-API-Key", auto_error=False, description="the service's API key")


def get_core(request: Request) -> Core:
    """The app's :class:`Core`."""
    core: Core = request.app.state.core
    return core


CoreDep = Annotated[Core, Depends(get_core)]


def require_write(
    request: Request,
    core: CoreDep,
    bearer: Annotated[HTTPAuthorizationCredentials | None, Security(_bearer)],
    key: Annotated[str | None, Security(_key_header)],
) -> None:
    """When an API key is configured, a write needs it (bearer token or ``X-API-Key``).

    :class:`~cleave.api.auth.ApiKeyMiddleware` already refused a write without it before
    the body was read; this dependency declares the security scheme in the OpenAPI
    document and checks again for apps mounted without the middleware."""
    expected = core.settings.api_key
    if not expected:
        return
    del bearer, key  # declared for the OpenAPI security scheme; parsed strictly below
    problem = credential_problem(
        request.headers.get("authorization"), request.headers.get("x-api-key"), expected
    )
    if problem is not None:
        raise problem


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
