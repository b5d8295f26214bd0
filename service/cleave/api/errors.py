"""The one boundary where errors become RFC 9457 ``application/problem+json``.

Domain code raises :class:`~cleave.errors.CleaveError` subclasses (never an HTTP
exception); the web layer raises :class:`ProblemError` for HTTP-only conditions (415,
413, 401, 406, 503). :func:`install` registers handlers that map both, FastAPI's request
validation errors, Starlette's routing errors and any unexpected exception to a problem
body. An unexpected exception is logged with its traceback and answered with a 500 whose
detail names only a reference: no traceback ever reaches a client.
"""

from __future__ import annotations

import logging
import uuid
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.responses import JSONResponse, Response
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from cleave.errors import (
    CleaveError,
    FractureError,
    GeometryError,
    MeshError,
    MeshFormatError,
    MeshLimitError,
    NotFoundError,
    PatternError,
    PatternFormatError,
    StoreError,
)

log = logging.getLogger("cleave.api")

PROBLEM_JSON = "application/problem+json"
TYPE_BASE = "urn:cleave:problem:"

#: (exception class, status, slug, title) — the first match wins, most specific first.
DOMAIN_ERRORS: tuple[tuple[type[BaseException], int, str, str], ...] = (
    (NotFoundError, 404, "not-found", "Not found"),
    (MeshLimitError, 413, "mesh-too-large", "Mesh over the service limits"),
    (MeshFormatError, 422, "bad-mesh-file", "Unreadable mesh file"),
    (MeshError, 422, "mesh-refused", "Mesh cannot be fractured"),
    (PatternFormatError, 422, "bad-pattern-file", "Unreadable pattern file"),
    (PatternError, 422, "bad-pattern", "Invalid pattern parameters"),
    (FractureError, 422, "bad-fracture-request", "Fracture request refused"),
    (GeometryError, 422, "bad-geometry", "Invalid geometry"),
    (StoreError, 503, "storage-unavailable", "Storage failure"),
)

HTTP_TITLES: dict[int, tuple[str, str]] = {
    400: ("bad-request", "Bad request"),
    401: ("unauthorized", "API key required"),
    404: ("not-found", "Not found"),
    405: ("method-not-allowed", "Method not allowed"),
    406: ("not-acceptable", "Not acceptable"),
    413: ("payload-too-large", "Request body too large"),
    415: ("unsupported-media-type", "Unsupported media type"),
    422: ("validation-error", "Invalid request"),
    500: ("internal-error", "Internal server error"),
    503: ("unavailable", "Service unavailable"),
}


class ProblemError(Exception):
    """An HTTP-level refusal raised by the web layer (not by domain code)."""

    def __init__(
        self,
        status: int,
        detail: str,
        *,
        headers: dict[str, str] | None = None,
        slug: str | None = None,
        title: str | None = None,
        **extensions: Any,
    ) -> None:
        super().__init__(detail)
        default_slug, default_title = HTTP_TITLES.get(status, ("error", "Error"))
        self.status = status
        self.detail = detail
        self.slug = slug or default_slug
        self.title = title or default_title
        self.headers = headers or {}
        self.extensions = extensions


class PayloadTooLargeError(ProblemError):
    """413: a request body over the limit (counted as the bytes arrive)."""

    def __init__(self, limit: int) -> None:
        super().__init__(413, f"request body exceeds the limit of {limit} bytes", limit=limit)


class UnsupportedMediaTypeError(ProblemError):
    """415: a request body in a media type the operation does not take."""

    def __init__(self, got: str, accepted: list[str]) -> None:
        super().__init__(
            415,
            f"unsupported Content-Type {got or '(none)'!r}; expected one of " + ", ".join(accepted),
            accepted=accepted,
        )


class NotAcceptableError(ProblemError):
    """406: no representation matches the ``Accept`` header."""

    def __init__(self, got: str, offered: list[str]) -> None:
        super().__init__(
            406, f"cannot produce {got!r}; available: {', '.join(offered)}", offered=offered
        )


class OverloadedError(ProblemError):
    """503 with ``Retry-After``: every worker busy and the queue full."""

    def __init__(self, detail: str, retry_after: int) -> None:
        super().__init__(503, detail, headers={"Retry-After": str(retry_after)}, slug="overloaded")


def problem_body(
    status: int,
    slug: str,
    title: str,
    detail: str,
    instance: str | None = None,
    **extensions: Any,
) -> dict[str, Any]:
    """An RFC 9457 problem object."""
    body: dict[str, Any] = {
        "type": TYPE_BASE + slug,
        "title": title,
        "status": status,
        "detail": detail,
    }
    if instance:
        body["instance"] = instance
    body.update(extensions)
    return body


def problem_response(
    status: int, body: dict[str, Any], headers: dict[str, str] | None = None
) -> JSONResponse:
    """``body`` as an ``application/problem+json`` response."""
    return JSONResponse(body, status_code=status, headers=headers, media_type=PROBLEM_JSON)


def domain_problem(exc: BaseException, instance: str | None = None) -> dict[str, Any]:
    """The problem body for a :class:`CleaveError` (or any exception: then a 500)."""
    for cls, status, slug, title in DOMAIN_ERRORS:
        if isinstance(exc, cls):
            return problem_body(status, slug, title, _one_line(exc), instance)
    if isinstance(exc, CleaveError):
        return problem_body(422, "refused", "Request refused", _one_line(exc), instance)
    return internal_problem(exc, instance)


def internal_problem(exc: BaseException, instance: str | None = None) -> dict[str, Any]:
    """Log ``exc`` with its traceback; a 500 body naming only a reference."""
    ref = uuid.uuid4().hex[:12]
    log.error("internal error %s at %s", ref, instance or "-", exc_info=exc)
    return problem_body(
        500,
        "internal-error",
        "Internal server error",
        f"the server failed to handle the request (reference {ref})",
        instance,
        reference=ref,
    )


def _one_line(exc: BaseException) -> str:
    return (str(exc) or type(exc).__name__).replace("\n", " ")


def _validation_detail(errors: list[dict[str, Any]]) -> tuple[int, str, list[dict[str, Any]]]:
    items = []
    status = 422
    for err in errors:
        loc = [str(p) for p in err.get("loc", ())]
        if err.get("type") == "json_invalid":
            status = 400
        items.append({"location": ".".join(loc), "message": str(err.get("msg", "invalid"))})
    first = items[0] if items else {"location": "", "message": "invalid request"}
    detail = f"{first['location']}: {first['message']}" if first["location"] else first["message"]
    if len(items) > 1:
        detail += f" (and {len(items) - 1} more)"
    return status, detail, items


def _allowed_methods(request: Request) -> list[str]:
    """Every method some route serves at the request's path (for ``Allow``): the routes
    of included routers too (FastAPI keeps them inside the router objects it includes)."""
    path = request.url.path
    methods: set[str] = set()

    def walk(routes: Any, prefix: str, depth: int) -> None:
        for route in routes or ():
            inner = getattr(route, "original_router", None)
            if inner is not None and depth < 8:
                context = getattr(route, "include_context", None)
                walk(inner.routes, prefix + str(getattr(context, "prefix", "") or ""), depth + 1)
                continue
            regex = getattr(route, "path_regex", None)
            verbs = getattr(route, "methods", None)
            if regex is None:
                if getattr(route, "routes", None) is not None and depth < 8:
                    walk(route.routes, prefix + str(getattr(route, "path", "") or ""), depth + 1)
                continue
            if verbs and path.startswith(prefix) and regex.match(path[len(prefix) :]):
                methods.update(str(v).upper() for v in verbs)

    walk(request.app.routes, "", 0)
    return sorted(methods)


class InternalErrorMiddleware:
    """Answers an unexpected exception with the 500 problem itself (logged once, with the
    reference the body names) rather than letting it reach the server, which would log
    it again and reset the client's keep-alive connection."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started = False

        async def tracking_send(message: Message) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, receive, tracking_send)
        except Exception as exc:
            body = internal_problem(exc, scope.get("path"))
            if started:  # a response under way just ends (fragment streams send FAIL)
                return
            await problem_response(500, body)(scope, receive, send)


def install(app: FastAPI) -> None:
    """Register the problem+json handlers on ``app``."""

    async def on_problem(request: Request, exc: Exception) -> Response:
        assert isinstance(exc, ProblemError)
        body = problem_body(
            exc.status, exc.slug, exc.title, exc.detail, request.url.path, **exc.extensions
        )
        return problem_response(exc.status, body, exc.headers)

    async def on_cleave(request: Request, exc: Exception) -> Response:
        body = domain_problem(exc, request.url.path)
        return problem_response(body["status"], body)

    async def on_validation(request: Request, exc: Exception) -> Response:
        assert isinstance(exc, RequestValidationError)
        status, detail, items = _validation_detail(list(exc.errors()))
        slug, title = HTTP_TITLES[status]
        body = problem_body(status, slug, title, detail, request.url.path, errors=items)
        return problem_response(status, body)

    async def on_http(request: Request, exc: Exception) -> Response:
        assert isinstance(exc, StarletteHTTPException)
        slug, title = HTTP_TITLES.get(exc.status_code, ("error", "Error"))
        detail = exc.detail if isinstance(exc.detail, str) else title
        if exc.status_code == 413:
            body = problem_body(413, slug, title, detail, request.url.path)
            return problem_response(413, body)
        if exc.status_code == 404 and detail == "Not Found":
            detail = f"no resource at {request.url.path}"
        headers = dict(exc.headers or {})
        if exc.status_code == 405:
            given = headers.get("Allow") or headers.get("allow") or ""
            found = {m.strip().upper() for m in given.split(",") if m.strip()}
            allowed = sorted(found.union(_allowed_methods(request)))
            headers.pop("allow", None)
            detail = (
                f"method {request.method} not allowed on {request.url.path}; "
                f"allowed: {', '.join(allowed)}"
            )
            headers["Allow"] = ", ".join(allowed)
        body = problem_body(exc.status_code, slug, title, detail, request.url.path)
        return problem_response(exc.status_code, body, headers)

    async def on_unexpected(request: Request, exc: Exception) -> Response:
        return problem_response(500, internal_problem(exc, request.url.path))

    app.add_exception_handler(ProblemError, on_problem)
    app.add_exception_handler(CleaveError, on_cleave)
    app.add_exception_handler(RequestValidationError, on_validation)
    app.add_exception_handler(StarletteHTTPException, on_http)
    app.add_exception_handler(Exception, on_unexpected)
