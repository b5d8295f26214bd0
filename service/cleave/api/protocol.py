"""uvicorn's HTTP/1.1 protocol with problem+json answers to requests it cannot parse.

uvicorn refuses a request that is not valid HTTP (an invalid ``Content-Length``, a
malformed request line or header) itself, before the app sees it, with a plain-text
400. :class:`ProblemH11Protocol` answers the same refusal as an RFC 9457 problem, like
every other error of the service. Pass it as uvicorn's ``http`` protocol class.
"""

from __future__ import annotations

import json

import h11
from uvicorn.protocols.http.h11_impl import H11Protocol

from cleave.api.errors import PROBLEM_JSON, problem_body


class ProblemH11Protocol(H11Protocol):
    """:class:`H11Protocol` whose 400 for unparseable requests is problem+json."""

    def send_400_response(self, msg: str) -> None:
        body = json.dumps(
            problem_body(
                400,
                "bad-request",
                "Bad request",
                "the request is not valid HTTP/1.1 (for example an invalid Content-Length "
                "or a malformed request line or header)",
            ),
            separators=(",", ":"),
        ).encode()
        headers = [
            (b"content-type", PROBLEM_JSON.encode()),
            (b"content-length", str(len(body)).encode()),
            (b"connection", b"close"),
        ]
        events = (
            h11.Response(status_code=400, headers=headers, reason=b"Bad Request"),
            h11.Data(data=body),
            h11.EndOfMessage(),
        )
        try:
            output = b"".join(self.conn.send(event) or b"" for event in events)
        except h11.LocalProtocolError:  # the connection cannot take a response any more
            self.transport.close()
            return
        self.transport.write(output)
        self.transport.close()
