"""HTTP helpers: bounded body reading, content negotiation, immutable caching."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Any

from fastapi import Request
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.responses import Response
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from cleave.api.errors import (
    NotAcceptableError,
    PayloadTooLargeError,
    ProblemError,
    problem_body,
    problem_response,
)
from cleave_geometry.canonical import canonical_json

IMMUTABLE = "public, max-age=31536000, immutable"


async def read_body(request: Request, limit: int) -> bytes:
    """The request body, refused with 413 as soon as it exceeds ``limit`` bytes.

    ``Content-Length`` is checked first; the bytes are counted as they arrive too, so a
    chunked upload (no ``Content-Length``) cannot exceed the limit either.
    """
    declared = request.headers.get("content-length")
    if declared is not None:
        try:
            size = int(declared)
        except ValueError:
            raise ProblemError(400, f"invalid Content-Length {declared!r}") from None
        if size > limit:
            raise PayloadTooLargeError(limit)
    chunks: list[bytes] = []
    total = 0
    async for chunk in request.stream():
        total += len(chunk)
        if total > limit:
            raise PayloadTooLargeError(limit)
        chunks.append(chunk)
    return b"".join(chunks)


def media_type(request: Request) -> str:
    """The request's ``Content-Type`` without parameters, lower case."""
    return request.headers.get("content-type", "").split(";")[0].strip().lower()


def negotiate(request: Request, offered: list[str]) -> str:
    """The first of ``offered`` that ``Accept`` allows (the first if no ``Accept``)."""
    accept = request.headers.get("accept", "").strip()
    if not accept:
        return offered[0]
    ranges = _accept_ranges(accept)
    chosen: str | None = None
    chosen_q = 0.0
    for media in offered:
        q = _quality(media, ranges)
        if q is not None and q > chosen_q:
            chosen, chosen_q = media, q
    if chosen is None:
        raise NotAcceptableError(accept, offered)
    return chosen


def accepts_with(request: Request, media: str, param: str) -> bool:
    """Whether ``Accept`` lists ``media`` with the parameter ``param`` (``name=value``;
    spaces and quotes ignored) at a quality above 0."""
    for part in request.headers.get("accept", "").split(","):
        bits = [b.strip().replace(" ", "").replace('"', "").lower() for b in part.split(";")]
        if bits[0] == media and param in bits[1:] and _q_value(bits[1:]) > 0:
            return True
    return False


def _accept_ranges(accept: str) -> list[tuple[float, int, str]]:
    """``(quality, position, media range)`` of each range an ``Accept`` header lists."""
    ranges: list[tuple[float, int, str]] = []
    for pos, part in enumerate(accept.split(",")):
        bits = [b.strip() for b in part.split(";")]
        if bits[0]:
            ranges.append((_q_value(bits[1:]), pos, bits[0].lower()))
    return ranges


def _q_value(params: list[str]) -> float:
    """A media range's ``q`` parameter (1 if absent, 0 if malformed; the last one wins)."""
    q = 1.0
    for b in params:
        if b.startswith("q="):
            try:
                q = float(b[2:])
            except ValueError:
                q = 0.0
    return q


def _quality(media: str, ranges: list[tuple[float, int, str]]) -> float | None:
    """The quality ``ranges`` give ``media``: the most specific matching range decides
    (``None`` if no range matches)."""
    kind = media.split("/")[0]
    matches = [
        (2 if p == media else 1 if p == f"{kind}/*" else 0, q)
        for q, _pos, p in ranges
        if p in (media, f"{kind}/*", "*/*")
    ]
    if not matches:
        return None
    return max(matches)[1]


def etag_matches(request: Request, etag: str) -> bool:
    """True if ``If-None-Match`` lists ``etag`` (weak comparison) or is ``*``."""
    header = request.headers.get("if-none-match")
    if not header:
        return False
    if header.strip() == "*":
        return True
    bare = etag.removeprefix("W/")
    return any(tag.strip().removeprefix("W/") == bare for tag in header.split(","))


def immutable(
    request: Request,
    tag: str,
    content: bytes,
    media: str,
    headers: dict[str, str] | None = None,
) -> Response:
    """An immutable representation: strong ETag, one-year caching, 304 on a match."""
    etag = f'"{tag}"'
    base = {"ETag": etag, "Cache-Control": IMMUTABLE, **(headers or {})}
    if etag_matches(request, etag):
        return Response(status_code=304, headers=base)
    return Response(content, media_type=media, headers=base)


async def immutable_loaded(
    request: Request,
    tag: str,
    load: Callable[[], bytes],
    media: str,
    headers: dict[str, str] | None = None,
) -> Response:
    """:func:`immutable` for stored bytes: ``load()`` runs (in a thread, off the event
    loop) only when the client does not already hold this representation."""
    if etag_matches(request, f'"{tag}"'):
        return immutable(request, tag, b"", media, headers)
    return immutable(request, tag, await asyncio.to_thread(load), media, headers)


def immutable_json(request: Request, tag: str, data: Any) -> Response:
    """:func:`immutable` for a JSON body."""
    body = canonical_json(data)
    return immutable(request, tag, body, "application/json")


class BodyLimitMiddleware:
    """Refuses any request body over ``limit`` bytes with 413: at once when
    ``Content-Length`` says so, else while the bytes arrive (chunked uploads)."""

    def __init__(self, app: ASGIApp, limit: int) -> None:
        self.app = app
        self.limit = limit

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        for name, value in scope.get("headers", []):
            if name == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = -1
                if declared > self.limit:
                    response = problem_response(
                        413,
                        problem_body(
                            413,
                            "payload-too-large",
                            "Request body too large",
                            f"request body exceeds the limit of {self.limit} bytes",
                            scope.get("path"),
                            limit=self.limit,
                        ),
                    )
                    await response(scope, receive, send)
                    return
        seen = 0

        async def counting_receive() -> Message:
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.limit:
                    raise StarletteHTTPException(
                        413, f"request body exceeds the limit of {self.limit} bytes"
                    )
            return message

        await self.app(scope, counting_receive, send)
