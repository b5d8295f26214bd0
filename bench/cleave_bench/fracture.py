"""``cleave-bench fracture``: the engine against fair baselines, interleaved, in one run.

Sides, each given the same impact and seed in a round (a fresh impact on the mesh's
surface and a fresh pattern seed every round):

* ``cleave`` — :func:`cleave.engine.fracture` with the engine's defaults, the compound
  collision shapes and the GLB bytes included (the compact GLB of every round,
  ``compact_glb_bytes`` and the pass's ``compact_ms``, is made after the timed rounds);
* ``manifold_pipeline`` — the same pipeline with ``kernel="manifold"`` (manifold3d
  booleans per cell instead of the compiled cut; the same fragments);
* ``naive_culled`` — what a hand-written Voronoi fracture does: ``mesh ∩ hull(cell)`` by a
  manifold3d boolean for every cell whose box touches the mesh's box (cells that miss
  the box are culled for free, as Cleave culls them); for a local fracture only the
  broken cells, plus the remainder by one subtraction of their union. It makes no
  physics, shapes or GLB: it flatters the baseline, not Cleave.

Placement: the engine's default — the pattern covers the whole mesh from the impact
point (``scale`` unset), the direction is the surface's inward normal there.
"""

from __future__ import annotations

import dataclasses
import shutil
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from cleave.engine import FractureOptions, FractureRequest, fracture, fracture_stream
from cleave.engine import _manifold as mf
from cleave.engine.cut.reference import source_manifold
from cleave.engine.fracture import FractureStream, as_source
from cleave.engine.output.compact import compact_glb
from cleave.prep import prepare_mesh
from cleave.prep.model import PreparedMesh
from cleave_bench.meshes import mesh_path, refine
from cleave_bench.stats import interleave, provenance, spread
from cleave_patterns import Pattern, build

MANIFOLD = FractureOptions(kernel="manifold")


@dataclasses.dataclass(frozen=True)
class Round:
    """One round's request: a surface point, a pattern seed, a radius (local only)."""

    impact: tuple[float, float, float]
    seed: int
    radius: float | None


def _surface_points(prepared: PreparedMesh, count: int, seed: int) -> list[Any]:
    pos = prepared.surface.positions
    rng = np.random.default_rng(seed)
    return [tuple(float(x) for x in pos[i]) for i in rng.integers(0, len(pos), count)]


def _local_radius(prepared: PreparedMesh, pattern: Pattern, impact: Any, seed: int) -> float:
    """The radius that breaks the ``20`` nearest cells that reach the mesh (found with an
    untimed full fracture)."""
    full = fracture_stream(prepared, pattern, FractureRequest(impact, None, None, None, seed))
    reach = full.broken_cells
    d = np.sort(np.linalg.norm(full.cells.sites[reach] - full.alignment.origin, axis=1))
    k = min(20, len(d)) - 1
    return float(0.5 * (d[k] + d[k + 1])) if k + 1 < len(d) else float(d[k] * 1.001)


def _naive(prepared: PreparedMesh, stream: FractureStream) -> Callable[[], int]:
    """The culled naive fracture of ``stream``'s cells (``stream`` only lends them)."""
    man = source_manifold(as_source(prepared))
    lo, hi = np.asarray(prepared.bounds, dtype=np.float64)
    cells = stream.cells
    touch = np.all(cells.hi >= lo, axis=1) & np.all(cells.lo <= hi, axis=1)
    chosen = np.flatnonzero(touch & stream.broken)
    local = stream.local

    def run() -> int:
        hulls = [mf.hull_points(cells.cell_vertices(int(c))) for c in chosen]
        count = sum(1 for h in hulls if (man ^ h).num_tri() > 0)
        if local and hulls:
            rest = mf.subtract(man, [mf.union(hulls)])
            count += int(rest.num_tri() > 0)
        return count

    return run


@dataclasses.dataclass
class Case:
    """One benchmark case: a mesh, a pattern, full or local, and its rounds."""

    name: str
    prepared: PreparedMesh
    pattern: Pattern
    local: bool
    rounds: list[Round]


def _rounds(prepared: PreparedMesh, pattern: Pattern, n: int, local: bool) -> list[Round]:
    out = []
    for i, impact in enumerate(_surface_points(prepared, n, seed=len(prepared.id) + n)):
        radius = _local_radius(prepared, pattern, impact, i) if local else None
        out.append(Round(impact, i, radius))
    return out


def _cleave_side(case: Case, options: FractureOptions | None, sink: list[Any]) -> Any:
    def side(r: int) -> None:
        rd = case.rounds[r]
        res = fracture(
            case.prepared,
            case.pattern,
            FractureRequest(
                rd.impact, None, rd.radius, None, rd.seed, options or FractureOptions()
            ),
        )
        sink.append((res.summary(), res.to_glb()))

    return side


def _median_stages(summaries: list[dict[str, Any]]) -> dict[str, float]:
    keys = summaries[0]["timings_ms"].keys()
    return {k: round(statistics.median(s["timings_ms"][k] for s in summaries), 2) for k in keys}


def _first_fracture(case: Case, repeats: int) -> dict[str, Any]:
    """The first fracture of a mesh object (its per-mesh caches cold), ``repeats`` times."""
    samples = []
    rd = case.rounds[0]
    for _ in range(repeats):
        fresh = dataclasses.replace(case.prepared)
        t = time.perf_counter()
        fracture(
            fresh, case.pattern, FractureRequest(rd.impact, None, rd.radius, None, rd.seed)
        ).to_glb()
        samples.append(1e3 * (time.perf_counter() - t))
    return spread(samples)


def run_case(case: Case, with_manifold: bool) -> dict[str, Any]:
    """Every side of ``case``, interleaved over its rounds (the first round is the
    untimed warm-up of every side)."""
    made: list[Any] = []
    slow: list[Any] = []
    streams = [
        fracture_stream(
            case.prepared, case.pattern, FractureRequest(rd.impact, None, rd.radius, None, rd.seed)
        )
        for rd in case.rounds
    ]
    naive = [_naive(case.prepared, s) for s in streams]
    sides: dict[str, Callable[[int], object]] = {
        "cleave": _cleave_side(case, None, made),
        "naive_culled": lambda r: naive[r](),
    }
    if with_manifold:
        sides["manifold_pipeline"] = _cleave_side(case, MANIFOLD, slow)
    timed = interleave({k: _shift(v) for k, v in sides.items()}, len(case.rounds) - 1)
    out: dict[str, Any] = {
        **_describe(case),
        "sides": {k: spread(v) for k, v in timed.items()},
        **_outputs(made[1:], streams[1:]),
        "first_fracture": _first_fracture(case, 3),
    }
    med = {k: v["median_ms"] for k, v in out["sides"].items()}
    out["ratio_vs_naive_culled"] = round(med["naive_culled"] / med["cleave"], 2)
    if with_manifold:
        out["ratio_vs_manifold_pipeline"] = round(med["manifold_pipeline"] / med["cleave"], 2)
    return out


def _describe(case: Case) -> dict[str, Any]:
    """What ``case`` fractures: mesh, cells, local or not, timed rounds and radii."""
    return {
        "case": case.name,
        "mesh": case.prepared.id,
        "mesh_triangles": case.prepared.surface.triangle_count,
        "cells": case.pattern.count,
        "local": case.local,
        "rounds": len(case.rounds) - 1,
        "radius": [rd.radius for rd in case.rounds[1:]] if case.local else None,
    }


def _outputs(made: list[Any], streams: list[FractureStream]) -> dict[str, Any]:
    """Medians of what the timed ``cleave`` rounds made (``made``: summary and GLB per
    round; ``streams``: the same requests' streams), and of their compact GLBs."""
    summaries = [s for s, _ in made]
    compact = [_compacted(glb) for _, glb in made]
    return {
        "fragments": statistics.median(s["fragments"] for s in summaries),
        "broken_cells": statistics.median(len(s.broken_cells) for s in streams),
        "glb_bytes": int(statistics.median(len(glb) for _, glb in made)),
        "compact_glb_bytes": int(statistics.median(n for n, _ in compact)),
        "compact_ms": round(statistics.median(ms for _, ms in compact), 2),
        "stages_ms": _median_stages(summaries),
        "fallbacks": [s["fallback"] for s in summaries if s["fallback"]],
    }


def _compacted(glb: bytes) -> tuple[int, float]:
    """The size of the compact form of ``glb`` (what ``FractureOptions(compact=True)``
    writes: the same bytes but for the result's IDs, which have the same length) and the
    time of the pass, ms."""
    t = time.perf_counter()
    size = len(compact_glb(glb))
    return size, 1e3 * (time.perf_counter() - t)


def _shift(side: Callable[[int], object]) -> Callable[[int], object]:
    """Round ``r`` of the timed loop is case round ``r + 1``; the warm-up (``r < 0``)
    runs round 0."""
    return lambda r: side(r + 1 if r >= 0 else 0)


def _blender() -> dict[str, Any]:
    path = shutil.which("blender")
    if path is None:
        return {"available": False, "note": "blender is not installed on this machine"}
    return {"available": True, "path": path, "note": "present but not measured by this run"}


def run(rounds: int = 7, only: tuple[str, ...] = ()) -> dict[str, Any]:
    """Every case (bunny 200, 1000, local ≈20, refined 4×; Spot 200), ``rounds`` timed
    rounds per side each."""
    from cleave.allocator import keep_freed_memory
    from cleave.engine import engine_threads

    keep_freed_memory()
    bunny = prepare_mesh(mesh_path("stanford-bunny.obj").read_bytes(), "stanford-bunny.obj")
    spot = prepare_mesh(mesh_path("spot.obj").read_bytes(), "spot.obj")
    p200, p1000 = build("uniform-200"), build("uniform-1000")
    n = rounds + 1
    plans: list[tuple[str, Callable[[], Case], bool]] = [
        ("bunny-200", lambda: _case("bunny-200", bunny, p200, n, False), True),
        ("bunny-1000", lambda: _case("bunny-1000", bunny, p1000, n, False), True),
        ("bunny-local-20", lambda: _case("bunny-local-20", bunny, p200, n, True), True),
        (
            "bunny-refined-4x",
            lambda: _case("bunny-refined-4x", refine(bunny), p200, n, False),
            False,
        ),
        ("spot-200", lambda: _case("spot-200", spot, p200, n, False), True),
    ]
    cases = []
    for name, make, with_manifold in plans:
        if only and name not in only:
            continue
        cases.append(run_case(make(), with_manifold))
    return {
        "benchmark": "fracture",
        "provenance": provenance(),
        "engine_threads": engine_threads(),
        "placement": "engine default: the pattern covers the mesh from the impact (scale "
        "unset); impacts are surface vertices, one per round; direction: inward normal",
        "peers": {"blender_cell_fracture": _blender()},
        "cases": cases,
    }


def _case(name: str, prepared: PreparedMesh, pattern: Pattern, n: int, local: bool) -> Case:
    return Case(name, prepared, pattern, local, _rounds(prepared, pattern, n, local))
