"""The API key: checked on every write (POST, PUT, PATCH, DELETE) before the request body
is read, so an unauthenticated client never makes the service receive, parse or
validate anything (a 50 MB body without the key gets its 401 at once)."""

from __future__ import annotations

import hmac

from starlette.types import ASGIApp, Receive, Scope, Send

from cleave.api.errors import ProblemError, problem_body, problem_response

#: The methods that need the key when one is configured (reads stay open).
WRITE_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})


def credential_problem(
    authorization: str | None, x_api_key: str | None, expected: str
) -> ProblemError | None:
    """``None`` if the credentials sent are the key; else the 401 to answer.

    The key comes as ``Authorization: Bearer <key>`` or ``X-API-Key: <key>``; every
    credential sent must be the key (a wrong one is never outvoted by a right one), and
    any other ``Authorization`` scheme (Basic, …) is a wrong credential, not an absent one.
    """
    given = [x_api_key] if x_api_key is not None else []
    if authorization is not None:
        scheme, _, token = authorization.partition(" ")
        given.append(token.strip() if scheme.lower() == "bearer" else "\0" + authorization)
    if not given:
        return ProblemError(
            401,
            "this operation needs the API key (Authorization: Bearer <key> or X-API-Key)",
            headers={"WWW-Authenticate": 'Bearer realm="cleave"'},
        )
    want = expected.encode()
    if not all(hmac.compare_digest(c.encode("utf-8", "surrogateescape"), want) for c in given):
        return ProblemError(
            401,
            "the API key is not valid",
            headers={"WWW-Authenticate": 'Bearer realm="cleave", error="invalid_token"'},
        )
    return None


class ApiKeyMiddleware:
    """Answers 401 to a write without the key before the app (or anything that reads the
    body) runs; the body is never received."""

    def __init__(self, app: ASGIApp, key: str | None) -> None:
        self.app = app
        self.key = key or None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if self.key is None or scope["type"] != "http" or scope["method"] not in WRITE_METHODS:
            await self.app(scope, receive, send)
            return
        authorization: str | None = None
        x_api_key: str | None = None
        for name, value in scope.get("headers", []):
            # Latin-1 is how HTTP header bytes map to text (every byte is valid).
            if name == b"authorization":
                authorization = value.decode("latin-1")
            elif name == b"x-api-key":
                x_api_key = value.decode("latin-1")
        problem = credential_problem(authorization, x_api_key, self.key)
        if problem is None:
            await self.app(scope, receive, send)
            return
        body = problem_body(
            problem.status, problem.slug, problem.title, problem.detail, scope.get("path")
        )
        # The body is never read: the server discards whatever of it still arrives (no
        # parsing, no buffering) and the connection stays usable for the next request.
        await problem_response(problem.status, body, problem.headers)(scope, receive, send)
