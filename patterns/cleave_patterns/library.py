"""The built-in pattern library: ready patterns, made deterministically by this code."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Any

from cleave_patterns.errors import PatternError
from cleave_patterns.pattern import Pattern, PatternSpec, generate
from cleave_patterns.progress import ProgressCallback, no_progress


@dataclass(frozen=True)
class BuiltinPattern:
    """A named entry of the library."""

    name: str
    description: str
    kind: str
    cells: int
    seed: int
    params: tuple[tuple[str, Any], ...] = ()
    region: str = "cube"

    @property
    def spec(self) -> PatternSpec:
        """The entry's validated spec."""
        return PatternSpec.create(
            self.kind, self.cells, self.seed, self.region, **dict(self.params)
        )


BUILTINS: tuple[BuiltinPattern, ...] = (
    BuiltinPattern("uniform-64", "64 irregular chunks of similar size", "uniform", 64, 1),
    BuiltinPattern("uniform-200", "200 irregular chunks of similar size", "uniform", 200, 1),
    BuiltinPattern("uniform-1000", "1000 small irregular chunks", "uniform", 1000, 1),
    BuiltinPattern(
        "impact-200",
        "200 cells, small at the impact, growing with distance",
        "clustered",
        200,
        1,
        (("bias", 1.0),),
    ),
    BuiltinPattern(
        "glass",
        "radial glass: 10 sectors x 6 rings of widening cracks",
        "radial",
        60,
        1,
    ),
    BuiltinPattern(
        "splinters",
        "120 long splinters along the impact axis (wood)",
        "anisotropic",
        120,
        1,
        (("scale", (1.0, 1.0, 5.0)),),
    ),
    BuiltinPattern(
        "bricks",
        "4x4x4 staggered brick-like chunks",
        "grid",
        64,
        1,
        (("stagger", True), ("jitter", 0.1)),
    ),
    BuiltinPattern("even-200", "200 even cells (Lloyd-relaxed)", "lloyd", 200, 1),
)


def builtin(name: str) -> BuiltinPattern:
    """The library entry called ``name``."""
    for entry in BUILTINS:
        if entry.name == name:
            return entry
    names = ", ".join(e.name for e in BUILTINS)
    raise PatternError(f"no built-in pattern {name!r}; the library has: {names}")


@cache
def build(name: str) -> Pattern:
    """Generate (once per process) the built-in pattern ``name``."""
    return generate(builtin(name).spec)


def build_all(progress: ProgressCallback = no_progress) -> list[tuple[BuiltinPattern, Pattern]]:
    """Every built-in pattern, in library order."""
    out = []
    for i, entry in enumerate(BUILTINS):
        out.append((entry, build(entry.name)))
        progress((i + 1) / len(BUILTINS))
    return out
