"""Bounded JSON request bodies: a byte limit and a value budget, enforced before parsing.

A JSON body is parsed on the event loop (by FastAPI, or a route's own validation), and
parsing holds the interpreter: a 50 MB body would stall every other request for seconds.
No JSON request needs more than :data:`~cleave.api.schemas.MAX_JSON_BYTES` (the largest
is a fracture with a 4 MiB interior texture in base64: one string, parsed fast) nor more
than :data:`MAX_JSON_VALUES` separators (``[``, ``{``, ``,``, ``:`` — the largest is a
pattern of 100,000 points), so :class:`JsonBodyLimitMiddleware` receives the body itself,
answers 413 beyond either (at once when ``Content-Length`` is over the byte limit), and
passes the bytes on. Parsing a body within both bounds takes at most ~0.1 s.
"""

from __future__ import annotations

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from cleave.api.errors import problem_body, problem_response

#: Most structural characters (``[ { , :``) in a JSON request body.
MAX_JSON_VALUES = 500_000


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


def json_values(body: bytes) -> int:
    """The structural characters of a JSON text (an upper bound on its values, cheap)."""
    return sum(body.count(c) for c in (b"[", b"{", b",", b":"))


class JsonBodyLimitMiddleware:
    """Refuses a JSON body over ``limit`` bytes or :data:`MAX_JSON_VALUES` with 413 before
    the app parses it (a glTF upload, ``model/gltf+json``, is a mesh file: not limited
    here)."""

    def __init__(self, app: ASGIApp, limit: int, max_values: int = MAX_JSON_VALUES) -> None:
        self.app = app
        self.limit = limit
        self.max_values = max_values

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or not is_json(scope):
            await self.app(scope, receive, send)
            return
        declared = [bytes(v).strip() for n, v in scope.get("headers", []) if n == b"content-length"]
        if any(d.isdigit() and int(d) > self.limit for d in declared):
            await self._refuse(scope, receive, send, self._too_large())
            return
        chunks: list[bytes] = []
        total = 0
        while True:
            message = await receive()
            if message["type"] != "http.request":  # the client left: nothing to answer
                return
            chunk = message.get("body", b"")
            total += len(chunk)
            if total > self.limit:
                await self._refuse(scope, receive, send, self._too_large())
                return
            chunks.append(chunk)
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        if json_values(body) > self.max_values:
            detail = f"the JSON body has over {self.max_values} values"
            await self._refuse(scope, receive, send, (detail, {"max_values": self.max_values}))
            return
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()  # after the body: wait for a disconnect

        await self.app(scope, replay, send)

    def _too_large(self) -> tuple[str, dict[str, int]]:
        return f"request body exceeds the limit of {self.limit} bytes", {"limit": self.limit}

    async def _refuse(
        self, scope: Scope, receive: Receive, send: Send, what: tuple[str, dict[str, int]]
    ) -> None:
        detail, extra = what
        body = problem_body(
            413, "payload-too-large", "Request body too large", detail, scope.get("path"), **extra
        )
        await problem_response(413, body)(scope, receive, send)
