"""Cleave pattern authoring: site generators, bounded Voronoi cells, the pattern file
format, the built-in library, previews and the ``cleave pattern`` CLI.

Stands alone on the geometry core (numpy, scipy, numba): no meshes, no web.
"""

from cleave_patterns.errors import PatternError, PatternFormatError
from cleave_patterns.format import from_bytes, is_pattern_id, load, pattern_id, save, to_bytes
from cleave_patterns.library import BUILTINS, BuiltinPattern, build, builtin
from cleave_patterns.params import KINDS, MAX_CELLS
from cleave_patterns.pattern import Cell, Pattern, PatternSpec, generate
from cleave_patterns.region import Region

__all__ = [
    "BUILTINS",
    "KINDS",
    "MAX_CELLS",
    "BuiltinPattern",
    "Cell",
    "Pattern",
    "PatternError",
    "PatternFormatError",
    "PatternSpec",
    "Region",
    "build",
    "builtin",
    "from_bytes",
    "generate",
    "is_pattern_id",
    "load",
    "pattern_id",
    "save",
    "to_bytes",
]
