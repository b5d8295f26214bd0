"""The fracture benchmark: Cleave against the naive manifold3d baseline, same run."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from cleave.engine import _manifold as mf
from cleave.engine._parallel import engine_threads
from cleave.engine.align import align
from cleave.engine.cells import AlignedCells, align_cells
from cleave.engine.fracture import as_source, fracture
from cleave.engine.kernel_manifold import source_manifold
from cleave.prep.model import PreparedMesh, SurfaceMesh
from cleave_patterns import Pattern, build


def _interleaved(fns: list[Callable[[], object]], repeats: list[int]) -> list[tuple[float, float]]:
    """Median wall and process-CPU milliseconds of each ``fn``, the runs interleaved (one
    of each in turn) so that the machine's load falls on all of them alike."""
    wall: list[list[float]] = [[] for _ in fns]
    cpu: list[list[float]] = [[] for _ in fns]
    for r in range(max(repeats)):
        for i, fn in enumerate(fns):
            if r >= repeats[i]:
                continue
            t, c = time.perf_counter(), time.process_time()
            fn()
            wall[i].append(time.perf_counter() - t)
            cpu[i].append(time.process_time() - c)
    return [
        (1e3 * statistics.median(w), 1e3 * statistics.median(c))
        for w, c in zip(wall, cpu, strict=True)
    ]


def naive(prepared: PreparedMesh, cells: AlignedCells) -> int:
    """The baseline: ``mesh ^ hull(cell)`` for every cell, no culling; returns pieces."""
    src = as_source(prepared)
    man = source_manifold(src)
    count = 0
    for c in range(cells.count):
        hull = mf.hull_points(cells.cell_vertices(c))
        if (man ^ hull).num_tri() > 0:
            count += 1
    return count


def refine(prepared: PreparedMesh, times: int = 1) -> PreparedMesh:
    """The mesh with every triangle split in four (midpoints), ``times`` times."""
    s = prepared.surface
    pos, tri = s.positions, s.triangles.astype(np.int64)
    uv, nrm = s.corner_uvs, s.corner_normals
    mats, gen = s.materials, s.generated
    for _ in range(times):
        n = len(pos)
        e = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
        uniq, inv = np.unique(e[:, 0] * n + e[:, 1], return_inverse=True)
        mid = 0.5 * (pos[uniq // n] + pos[uniq % n])
        m = n + inv.reshape(3, -1).T  # midpoints of edges 01, 12, 20
        a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
        m01, m12, m20 = m[:, 0], m[:, 1], m[:, 2]
        tri = np.concatenate(
            [
                np.column_stack([a, m01, m20]),
                np.column_stack([m01, b, m12]),
                np.column_stack([m20, m12, c]),
                np.column_stack([m01, m12, m20]),
            ]
        )
        pos = np.vstack([pos, mid])

        def split(x: Any) -> Any:
            if x is None:
                return None
            x0, x1, x2 = x[:, 0], x[:, 1], x[:, 2]
            h01, h12, h20 = (x0 + x1) / 2, (x1 + x2) / 2, (x2 + x0) / 2
            return np.concatenate(
                [
                    np.stack([x0, h01, h20], 1),
                    np.stack([h01, x1, h12], 1),
                    np.stack([h20, h12, x2], 1),
                    np.stack([h01, h12, h20], 1),
                ]
            ).astype(x.dtype)

        uv, nrm = split(uv), split(nrm)
        mats, gen = np.tile(mats, 4), np.tile(gen, 4)
    surface = SurfaceMesh(pos, tri.astype(np.int32), uv, nrm, mats, gen, s.material_names)
    return PreparedMesh(
        id=f"{prepared.id}-refined{times}",
        surface=surface,
        volume=prepared.volume,
        bounds=prepared.bounds,
        hulls=prepared.hulls,
    )


def _case(
    name: str,
    prepared: PreparedMesh,
    pattern: Pattern,
    impact: Any,
    scale: float,
    radius: float | None,
    repeats: int,
    naive_repeats: int,
) -> dict[str, Any]:
    src = as_source(prepared)
    source_manifold(src)  # the mesh's manifold is built once per prepared mesh (warm)
    al = align(src.surface, impact, (0.0, 0.0, 1.0), scale, 0)
    cells = align_cells(pattern, al)

    def cleave() -> None:
        fracture(prepared, pattern, impact, (0.0, 0.0, 1.0), radius, scale, 0).to_glb()

    cleave()  # warm: kernels loaded, the source's caches built
    (cleave_ms, cleave_cpu), (naive_ms, naive_cpu) = _interleaved(
        [cleave, lambda: naive(prepared, cells)], [repeats, naive_repeats]
    )
    result = fracture(prepared, pattern, impact, (0.0, 0.0, 1.0), radius, scale, 0)  # stages
    s = result.summary()
    broken = result.fragments
    return {
        "case": name,
        "cells": pattern.count,
        "mesh_triangles": src.surface.triangle_count,
        "naive_ms": round(naive_ms, 2),
        "cleave_ms": round(cleave_ms, 2),
        "ratio": round(naive_ms / cleave_ms, 2),
        # process CPU time (all threads): manifold3d's booleans use several cores
        "naive_cpu_ms": round(naive_cpu, 2),
        "cleave_cpu_ms": round(cleave_cpu, 2),
        "fragments": s["fragments"],
        "broken_cells": len({f.cell for f in broken if not f.remainder}),
        "remainder_fragments": s["remainder_fragments"],
        "triangles": s["triangles"],
        "kernel": s["kernel"],
        "stages_ms": s["timings_ms"],
    }


def run(mesh: Path, repeats: int = 9, naive_repeats: int = 5) -> dict[str, Any]:
    """Every case of ``cleave bench fracture`` on ``mesh`` (the shared bunny); both sides
    run in this process with the same allocator settings (the service's)."""
    from cleave.allocator import keep_freed_memory
    from cleave.prep import prepare_mesh

    keep_freed_memory()

    t = time.perf_counter()
    prepared = prepare_mesh(mesh.read_bytes(), mesh.name)
    prep_s = time.perf_counter() - t
    lo, hi = prepared.bounds
    centre = 0.5 * (lo + hi)
    scale = 0.75 * float(np.max(hi - lo))
    p200, p1000 = build("uniform-200"), build("uniform-1000")
    cases = [_case("uniform-200", prepared, p200, centre, scale, None, repeats, naive_repeats)]
    cases.append(_case("uniform-1000", prepared, p1000, centre, scale, None, repeats, 1))
    pos = prepared.surface.positions
    impact = pos[int(np.argmax(pos[:, 0]))]
    al = align(prepared.surface, impact, (0.0, 0.0, 1.0), scale, 0)
    sites = align_cells(p200, al).sites
    # the radius that breaks the 20 nearest cells reaching the bunny (found once, untimed)
    full = fracture(prepared, p200, impact, (0.0, 0.0, 1.0), None, scale, 0)
    reach = sorted({f.cell for f in full.fragments if not f.remainder})
    d = np.sort(np.linalg.norm(sites[reach] - impact, axis=1))
    k = min(20, len(d)) - 1
    radius = float(0.5 * (d[k] + d[k + 1])) if k + 1 < len(d) else float(d[k] * 1.001)
    cases.append(_case("local-20", prepared, p200, impact, scale, radius, repeats, naive_repeats))
    fine = refine(prepared, 1)
    cases.append(_case("refined-4x", fine, p200, centre, scale, None, repeats, 1))
    return {
        "mesh": mesh.name,
        "engine_threads": engine_threads(),
        "prepare_s": round(prep_s, 3),
        "impact": [float(x) for x in centre],
        "scale": scale,
        "repeats": repeats,
        "cases": cases,
    }


def default_mesh() -> Path:
    """``../shared/meshes/stanford-bunny.obj`` beside the checkout."""
    from cleave.errors import NotFoundError

    here = Path(__file__).resolve()
    for parent in here.parents:
        cand = parent.parent / "shared" / "meshes" / "stanford-bunny.obj"
        if cand.is_file():
            return cand
    raise NotFoundError("stanford-bunny.obj not found in ../shared/meshes; pass --mesh")
