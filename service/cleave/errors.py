"""Cleave's exception tree. Every error raised on purpose derives from ``CleaveError``;
its ``str()`` is a one-line, user-facing message. The HTTP layer maps each class to a
status code (``api/errors.py``); the CLI prints it on one line and exits 1.

::

    CleaveError                      (cleave_geometry.errors)
    ├── GeometryError                degenerate / non-finite / unbounded geometry
    ├── PatternError                 bad generator parameters (cleave_patterns)
    │   └── PatternFormatError       truncated, corrupted or foreign pattern file
    ├── MeshError                    a mesh that cannot be imported or made fracturable
    │   ├── MeshFormatError          unreadable / malformed / unsupported file
    │   └── MeshLimitError           over a configured size limit (file bytes, triangles)
    ├── FractureError                a fracture request that cannot be carried out
    ├── NotFoundError                an unknown ID (pattern, mesh, fragment, variant, job)
    ├── SettingError                 a ``CLEAVE_*`` variable with a bad value (``cleave.env``)
    └── StoreError                   storage failure (never leaves partial artifacts)
"""

from __future__ import annotations

from cleave_geometry.errors import CleaveError, GeometryError
from cleave_patterns.errors import PatternError, PatternFormatError


class MeshError(CleaveError, ValueError):
    """A mesh that cannot be imported or made fracturable; the message names the reason."""


class MeshFormatError(MeshError):
    """An unreadable, malformed, truncated or unsupported mesh file."""


class MeshLimitError(MeshError):
    """A mesh over a configured limit (file size, triangle count)."""


class FractureError(CleaveError, ValueError):
    """A fracture request that cannot be carried out (bad impact, scale, options)."""


class NotFoundError(CleaveError, LookupError):
    """An unknown ID."""


class SettingError(CleaveError, ValueError):
    """A ``CLEAVE_*`` variable (or setting) whose value is not allowed; names the variable."""


class StoreError(CleaveError, OSError):
    """A storage failure."""


__all__ = [
    "CleaveError",
    "FractureError",
    "GeometryError",
    "MeshError",
    "MeshFormatError",
    "MeshLimitError",
    "NotFoundError",
    "PatternError",
    "PatternFormatError",
    "SettingError",
    "StoreError",
]
