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
    request: Request,
    core: CoreDep,
    bearer: Annotated[HTTPAuthorizationCredentials | None, Security(_bearer)],
    key: Annotated[str | None, Security(_key_header)],
) -> None:
    """When an API key is configured, a write needs it (bearer token or ``X-API-Key``)."""
    expected = core.settings.api_key
    if not expected:
        return
    del bearer  # declared for the OpenAPI security scheme; parsed strictly below
    given = [key] if key is not None else []
    authorization = request.headers.get("authorization")
    if authorization is not None:
        scheme, _, token = authorization.partition(" ")
        # Any other scheme (Basic, …) is a wrong credential, not an absent one.
        given.append(token.strip() if scheme.lower() == "bearer" else "\0" + authorization)
    if not given:
        raise ProblemError(
            401,
            "this operation needs the API key (Authorization: Bearer <key> or X-API-Key)",
            headers={"WWW-Authenticate": 'Bearer realm="cleave"'},
        )
    # Every credential sent must be the key: a wrong one is never outvoted by a right one.
    if not all(hmac.compare_digest(c.encode(), expected.encode()) for c in given):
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
