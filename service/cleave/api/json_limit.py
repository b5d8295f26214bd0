"""A tighter body limit for JSON requests than for uploads.

A JSON body is parsed on the event loop (by FastAPI, or a route's own validation), and
parsing holds the interpreter: a 50 MB body would stall every other request for seconds.
No JSON request needs more than :data:`~cleave.api.schemas.MAX_JSON_BYTES` (the largest
is a fracture with a 4 MiB interior texture in base64), so JSON bodies are refused
beyond it with 413 — at once when ``Content-Length`` says so, else as the bytes arrive —
and a parse stalls the loop for at most a few hundred milliseconds.
"""

from __future__ import annotations

from starlette.types import ASGIApp, Receive, Scope, Send

from cleave.api.http import BodyLimitMiddleware


def is_json(scope: Scope) -> bool:
    """Whether the request's ``Content-Type`` is one FastAPI parses as JSON
    (``application/json``, ``application/*+json``)."""
    for name, value in scope.get("headers", []):
        if name == b"content-type":
            kind = bytes(value).split(b";")[0].strip().lower()
            return kind == b"application/json" or (
                kind.startswith(b"application/") and kind.endswith(b"+json")
            )
    return False


class JsonBodyLimitMiddleware:
    """:class:`~cleave.api.http.BodyLimitMiddleware` with ``limit`` for JSON bodies only
    (a glTF upload, ``model/gltf+json``, is a mesh file: it keeps the upload limit)."""

    def __init__(self, app: ASGIApp, limit: int) -> None:
        self.app = app
        self.limited = BodyLimitMiddleware(app, limit)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http" and is_json(scope):
            await self.limited(scope, receive, send)
        else:
            await self.app(scope, receive, send)
