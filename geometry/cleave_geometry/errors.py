"""The root of Cleave's exception tree, and the geometry core's own errors.

``CleaveError`` is the one base class every Cleave package raises from::

    CleaveError
    ├── GeometryError            (cleave_geometry: degenerate, non-finite, unbounded input)
    ├── PatternError             (cleave_patterns: bad generator parameters, bad pattern files)
    │   └── PatternFormatError   (truncated, corrupted or foreign pattern files)
    └── … service errors (mesh, fracture, store) in the ``cleave`` package
"""

from __future__ import annotations


class CleaveError(Exception):
    """Base class of every error Cleave raises on purpose; ``str()`` is a one-line message."""


class GeometryError(CleaveError, ValueError):
    """Input the geometry core cannot work with (degenerate, non-finite, unbounded)."""
