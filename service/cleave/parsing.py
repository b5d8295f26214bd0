"""Defensive parsing of client input: whatever a parser raises on bad bytes becomes a
one-line domain error naming the input (an HTTP 422), never an unexpected exception.

Parsers of untrusted files (trimesh, JSON, zip, the pattern reader) raise many kinds of
exceptions on malformed input — ``KeyError``, ``TypeError``, ``AttributeError``,
``RecursionError`` on deep nesting, ``MemoryError`` on absurd declared sizes. Anything a
parser raises that is not already a :class:`~cleave.errors.CleaveError` is reported as
``error(f"malformed {what}: …")``; the message keeps no file path or module name.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Callable
from typing import ParamSpec, TypeVar

from cleave.errors import CleaveError, MeshFormatError

log = logging.getLogger("cleave.parsing")

P = ParamSpec("P")
T = TypeVar("T")

_PATH = re.compile(r"(?:[A-Za-z]:)?(?:[\\/][\w.\-]+){2,}[\\/]?")


def scrub(text: str) -> str:
    """``text`` on one line with file paths replaced by ``<path>``."""
    return _PATH.sub("<path>", " ".join(text.split()))


def safe_reason(exc: BaseException, limit: int = 160) -> str:
    """A one-line reason for ``exc`` fit for a client: no paths, no module names."""
    if isinstance(exc, RecursionError):
        return "it is nested too deeply"
    if isinstance(exc, MemoryError):
        return "it declares more data than fits"
    if isinstance(exc, ImportError):
        return "it needs a reader this service does not have"
    if isinstance(exc, UnicodeError):
        return "it is not valid text in the expected encoding"
    text = scrub(str(exc))
    if not text:
        return f"the parser failed ({type(exc).__name__})"
    return text[:limit]


def parse_input(
    what: str,
    fn: Callable[P, T],
    *args: P.args,
    **kwargs: P.kwargs,
) -> T:
    """``fn(*args, **kwargs)`` with any exception but a :class:`CleaveError` reported as a
    :class:`~cleave.errors.MeshFormatError` ``malformed {what}: <reason>``.

    Use :func:`parse_input_as` for another error class (a pattern file's).
    """
    return parse_input_as(MeshFormatError, what, fn, *args, **kwargs)


def parse_input_as(
    error: type[CleaveError],
    what: str,
    fn: Callable[P, T],
    *args: P.args,
    **kwargs: P.kwargs,
) -> T:
    """:func:`parse_input` raising ``error`` (a :class:`CleaveError` subclass)."""
    try:
        return fn(*args, **kwargs)
    except CleaveError:
        raise
    except Exception as exc:
        # Kept in the log (with the traceback, at debug level) in case a parser has a
        # bug; the client learns only that its input could not be read.
        log.debug("unreadable %s", what, exc_info=exc)
        raise error(f"malformed {what}: {safe_reason(exc)}") from None
