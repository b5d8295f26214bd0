"""Pattern authoring errors (part of the tree rooted at :class:`CleaveError`)."""

from __future__ import annotations

from cleave_geometry.errors import CleaveError


class PatternError(CleaveError, ValueError):
    """Generator parameters or a pattern that cannot be used; the message names the reason."""


class PatternFormatError(PatternError):
    """A pattern file that is truncated, corrupted, of another format or version."""
