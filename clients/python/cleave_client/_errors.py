"""Errors raised by the client; each carries the server's RFC 9457 problem details."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any


class CleaveClientError(Exception):
    """Base class of every error this client raises."""


class APIError(CleaveClientError):
    """The service answered with a problem (``application/problem+json``)."""

    def __init__(self, status: int, problem: dict[str, Any], headers: dict[str, str]) -> None:
        self.status = status
        self.problem = problem
        self.headers = headers
        self.type: str = str(problem.get("type", "about:blank"))
        self.title: str = str(problem.get("title", ""))
        self.detail: str = str(problem.get("detail", ""))
        super().__init__(f"{status} {self.title}: {self.detail}")

    @property
    def slug(self) -> str:
        """The problem type without its ``urn:cleave:problem:`` prefix."""
        return self.type.rsplit(":", 1)[-1]


class BadRequestError(APIError):
    """400 / 422: the request is malformed or refused (see ``detail``)."""


class AuthError(APIError):
    """401: the API key is missing or wrong."""


class NotFoundError(APIError):
    """404: unknown ID or path."""


class TooLargeError(APIError):
    """413: body or mesh over the service limits."""


class OverloadedError(APIError):
    """503: the service is busy or warming up; retry after :attr:`retry_after` seconds."""

    @property
    def retry_after(self) -> float | None:
        """Seconds to wait (``Retry-After``), if the service said."""
        value = self.headers.get("retry-after")
        try:
            return float(value) if value is not None else None
        except ValueError:
            return None


class StreamError(CleaveClientError):
    """The fracture failed after the stream started (a ``FAIL`` frame), or the stream was
    cut off or malformed. ``problem`` holds the server's problem details when it sent any."""

    def __init__(self, message: str, problem: dict[str, Any] | None = None) -> None:
        super().__init__(message)
        self.problem = problem or {}


class JobFailedError(CleaveClientError):
    """A background job (mesh preparation) failed; ``problem`` says why."""

    def __init__(self, job: Mapping[str, Any]) -> None:
        self.job = dict(job)
        self.problem: dict[str, Any] = job.get("error") or {}
        super().__init__(
            f"job {job.get('id')} failed: {self.problem.get('detail', 'unknown error')}"
        )


class JobTimeoutError(CleaveClientError):
    """A job did not finish within the time the caller allowed."""


_BY_STATUS: dict[int, type[APIError]] = {
    400: BadRequestError,
    401: AuthError,
    404: NotFoundError,
    413: TooLargeError,
    422: BadRequestError,
    503: OverloadedError,
}


def error_for(status: int, problem: dict[str, Any], headers: dict[str, str]) -> APIError:
    """The exception class for a problem response."""
    return _BY_STATUS.get(status, APIError)(status, problem, headers)
