"""Generator kinds and their parameters: one table that the library, the CLI and the
service all read (names, types, defaults, ranges, help).

Every kind takes ``cells`` (1 … ``MAX_CELLS``), ``seed`` (0 … 2**63-1) and ``region``;
the table below lists the kind-specific parameters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

from cleave_patterns.errors import PatternError

MAX_CELLS = 100_000
MAX_SEED = 2**63 - 1

Kind = Literal["uniform", "clustered", "radial", "lloyd", "anisotropic", "grid", "points"]
KINDS: tuple[Kind, ...] = (
    "uniform",
    "clustered",
    "radial",
    "lloyd",
    "anisotropic",
    "grid",
    "points",
)

KIND_HELP: dict[str, str] = {
    "uniform": "N sites uniform in the region: irregular chunks of similar size.",
    "clustered": "Small cells near the impact, growing with distance (bias exponent), "
    "optionally in clusters of sites (NVIDIA Blast style).",
    "radial": "Glass: angular sectors x rings of geometrically growing width around the "
    "impact axis, with jitter (APEX-style defaults).",
    "lloyd": "Even cell sizes: uniform sites relaxed by Lloyd (centroidal Voronoi) iterations.",
    "anisotropic": "Cells stretched by a per-axis scale and rotated: splinters, slabs, grain.",
    "grid": "A jittered regular grid: brick-like chunks (optionally staggered rows).",
    "points": "User-given sites, strictly inside the region and pairwise distinct.",
}

ParamType = Literal["int", "float", "bool", "vec3", "ivec3", "points"]


@dataclass(frozen=True)
class ParamSpec:
    """One kind-specific generator parameter."""

    name: str
    type: ParamType
    default: Any
    help: str
    low: float | None = None
    high: float | None = None
    optional: bool = False  # may be None (then derived from other parameters)


PARAMS: dict[str, tuple[ParamSpec, ...]] = {
    "uniform": (),
    "clustered": (
        ParamSpec(
            "bias",
            "float",
            1.0,
            "radius exponent: a site's distance from the impact is u**bias (u uniform in "
            "[0,1)); 1/3 is uniform density, larger values crowd cells at the impact",
            0.2,
            10.0,
        ),
        ParamSpec(
            "clusters",
            "int",
            0,
            "number of clusters (0: no clusters); cluster centres follow the bias, "
            "cells//clusters sites scatter uniformly around each",
            0,
            MAX_CELLS,
        ),
        ParamSpec("cluster_radius", "float", 0.15, "radius of each cluster", 1e-3, 2.0),
    ),
    "radial": (
        ParamSpec("sectors", "int", 10, "angular sectors per ring", 3, 1000),
        ParamSpec("first_ring", "float", 0.06, "width of the innermost ring", 1e-3, 1.0),
        ParamSpec(
            "ring_scale", "float", 1.4, "each ring is this much wider than the last", 1.0, 4.0
        ),
        ParamSpec(
            "jitter", "float", 0.3, "random offset, as a fraction of a sector/ring", 0.0, 1.0
        ),
        ParamSpec(
            "layers", "int", 1, "layers through the thickness (z); 1 = cracks go through", 1, 64
        ),
    ),
    "lloyd": (
        ParamSpec("iterations", "int", 10, "Lloyd relaxation steps from uniform sites", 0, 500),
    ),
    "anisotropic": (
        ParamSpec(
            "scale",
            "vec3",
            (1.0, 1.0, 4.0),
            "per-axis stretch of the cells (x,y,z): (1,1,4) gives splinters along z",
            0.05,
            20.0,
        ),
        ParamSpec(
            "rotation",
            "vec3",
            (0.0, 0.0, 0.0),
            "rotation of the stretch axes, degrees about x, then y, then z",
            -360.0,
            360.0,
        ),
    ),
    "grid": (
        ParamSpec(
            "dims",
            "ivec3",
            None,
            "sites per axis (x,y,z), product = cells; default: the most cube-like factorisation",
            1,
            MAX_CELLS,
            optional=True,
        ),
        ParamSpec("jitter", "float", 0.25, "random offset, as a fraction of the spacing", 0.0, 0.9),
        ParamSpec("stagger", "bool", False, "offset alternate rows by half a brick (masonry)"),
    ),
    "points": (ParamSpec("points", "points", None, "the sites, a list of [x, y, z]"),),
}


def param_specs(kind: str) -> tuple[ParamSpec, ...]:
    """The kind-specific parameters of ``kind``; raises on an unknown kind."""
    if kind not in PARAMS:
        raise PatternError(f"unknown pattern kind {kind!r}; expected one of {', '.join(KINDS)}")
    return PARAMS[kind]


def normalize_params(kind: str, params: dict[str, Any], cells: int) -> dict[str, Any]:
    """Validate ``params`` for ``kind`` and fill in defaults (JSON-ready values)."""
    specs = {p.name: p for p in param_specs(kind)}
    unknown = sorted(set(params) - set(specs))
    if unknown:
        allowed = ", ".join(specs) or "none"
        raise PatternError(
            f"parameter {unknown[0]!r} does not apply to kind {kind!r} (its parameters: {allowed})"
        )
    out: dict[str, Any] = {}
    for name, spec in specs.items():
        value = params.get(name)
        out[name] = _coerce(kind, spec, spec.default if value is None else value, cells)
    if kind == "grid":
        out["dims"] = _grid_dims(out["dims"], cells)
    if kind == "clustered" and out["clusters"] > cells:
        raise PatternError(f"clusters ({out['clusters']}) cannot exceed cells ({cells})")
    return out


def _coerce(kind: str, spec: ParamSpec, value: Any, cells: int) -> Any:
    label = f"{kind} parameter {spec.name!r}"
    if value is None:
        if spec.optional:
            return None
        raise PatternError(f"{label} is required")
    if spec.type == "bool":
        return _as_bool(label, value)
    if spec.type == "int":
        return _check_range(label, spec, _as_int(label, value))
    if spec.type == "float":
        return _check_range(label, spec, _as_float(label, value))
    if spec.type in ("vec3", "ivec3"):
        return _as_vec3(label, spec, value)
    if spec.type == "points":
        return _as_points(label, value)
    raise AssertionError(spec.type)  # pragma: no cover


def _as_bool(label: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise PatternError(f"{label} must be true or false, got {value!r}")
    return value


def _as_vec3(label: str, spec: ParamSpec, value: Any) -> list[Any]:
    """Three range-checked numbers (integers for ``ivec3``) from a list or ``"x,y,z"``."""
    if isinstance(value, str):
        value = [v for v in value.replace(";", ",").split(",") if v.strip()]
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise PatternError(f"{label} needs three numbers x,y,z, got {value!r}")
    conv = _as_int if spec.type == "ivec3" else _as_float
    return [_check_range(label, spec, conv(label, v)) for v in value]


def _as_int(label: str, value: Any) -> int:
    if isinstance(value, bool):
        raise PatternError(f"{label} must be an integer, got {value!r}")
    if isinstance(value, int):
        return value
    if isinstance(value, float) and value.is_integer():
        return int(value)
    if isinstance(value, str):
        try:
            return int(value.strip())
        except ValueError:
            pass
    raise PatternError(f"{label} must be an integer, got {value!r}")


def _as_float(label: str, value: Any) -> float:
    if isinstance(value, bool):
        raise PatternError(f"{label} must be a number, got {value!r}")
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise PatternError(f"{label} must be a number, got {value!r}") from None
    if not math.isfinite(out):
        raise PatternError(f"{label} must be finite, got {value!r}")
    return out + 0.0  # normalises -0.0


def _check_range(label: str, spec: ParamSpec, value: Any) -> Any:
    if spec.low is not None and value < spec.low:
        raise PatternError(f"{label} must be >= {spec.low:g}, got {value!r}")
    if spec.high is not None and value > spec.high:
        raise PatternError(f"{label} must be <= {spec.high:g}, got {value!r}")
    return value


def _as_points(label: str, value: Any) -> list[list[float]]:
    if not isinstance(value, list | tuple) or not value:
        raise PatternError(f"{label} must be a non-empty list of [x, y, z]")
    if len(value) > MAX_CELLS:
        raise PatternError(f"{label}: at most {MAX_CELLS} points, got {len(value)}")
    out = []
    for i, p in enumerate(value):
        if not isinstance(p, list | tuple) or len(p) != 3:
            raise PatternError(f"{label}: point {i} is not [x, y, z]: {p!r}")
        out.append([_as_float(f"{label} point {i}", c) for c in p])
    return out


def _grid_dims(dims: list[int] | None, cells: int) -> list[int]:
    if dims is not None:
        if dims[0] * dims[1] * dims[2] != cells:
            raise PatternError(
                f"grid parameter 'dims' {dims} has {dims[0] * dims[1] * dims[2]} sites, "
                f"but cells is {cells}"
            )
        return dims
    best: tuple[float, list[int]] | None = None
    for a in range(1, cells + 1):
        if cells % a:
            continue
        rest = cells // a
        for b in range(1, rest + 1):
            if rest % b:
                continue
            c = rest // b
            spread = max(a, b, c) / min(a, b, c)
            if best is None or spread < best[0]:
                best = (spread, [a, b, c])
    assert best is not None
    # Largest count along z (the impact direction): slabs stack into the object.
    return sorted(best[1])


def check_cells(cells: Any) -> int:
    """Validate a cell count."""
    n = _as_int("cells", cells)
    if not 1 <= n <= MAX_CELLS:
        raise PatternError(f"cells must be between 1 and {MAX_CELLS}, got {n}")
    return n


def check_seed(seed: Any) -> int:
    """Validate a seed."""
    s = _as_int("seed", seed)
    if not 0 <= s <= MAX_SEED:
        raise PatternError(f"seed must be between 0 and 2**63-1, got {s}")
    return s
