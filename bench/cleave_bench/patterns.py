"""Pattern-generation benchmark: Cleave's cells/s against a scipy baseline, same run.

The baseline is what a hand-rolled generator would do: ``scipy.spatial.Delaunay`` for
the neighbours, then one ``HalfspaceIntersection`` per cell (bisectors of the Delaunay
neighbours plus the six cube planes). It yields only each cell's vertices; Cleave
also builds faces, planes, neighbours, areas, volumes and centroids.
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import Delaunay, HalfspaceIntersection

from cleave_geometry import cube, voronoi_cells

_CUBE_HALFSPACES = np.array(
    [[1, 0, 0, -1], [-1, 0, 0, -1], [0, 1, 0, -1], [0, -1, 0, -1], [0, 0, 1, -1], [0, 0, -1, -1]],
    dtype=np.float64,
)


def baseline_cells(sites: NDArray[np.float64]) -> int:
    """Delaunay + per-cell HalfspaceIntersection; returns the vertex count (as a check)."""
    tri = Delaunay(sites)
    indptr, neighbours = tri.vertex_neighbor_vertices
    total = 0
    for i in range(len(sites)):
        nb = neighbours[indptr[i] : indptr[i + 1]]
        normals = sites[nb] - sites[i]
        offsets = np.einsum("ij,ij->i", normals, 0.5 * (sites[nb] + sites[i]))
        hs = np.vstack([np.column_stack([normals, -offsets]), _CUBE_HALFSPACES])
        total += len(HalfspaceIntersection(hs, sites[i]).intersections)
    return total


def _median_seconds(fn: Callable[[], Any], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def run(
    sizes: Sequence[int] = (200, 1000, 5000), repeats: int = 5, seed: int = 1
) -> dict[str, Any]:
    """Benchmark both generators on uniform sites; returns the JSON report."""
    region = cube()
    rng = np.random.default_rng(seed)
    voronoi_cells(rng.uniform(-1, 1, (64, 3)), region)  # compile / load the kernel first
    rows = []
    for n in sizes:
        sites = rng.uniform(-0.999, 0.999, (n, 3))
        reps = max(1, repeats if n <= 1000 else repeats // 2)
        ours1 = _median_seconds(partial(voronoi_cells, sites, region, threads=1), reps)
        ours = _median_seconds(partial(voronoi_cells, sites, region), reps)
        base = _median_seconds(partial(baseline_cells, sites), max(1, reps // 2))
        rows.append(
            {
                "cells": n,
                "cleave_cells_per_s": round(n / ours),
                "cleave_1_thread_cells_per_s": round(n / ours1),
                "baseline_cells_per_s": round(n / base),
                "ratio": round(base / ours, 2),
                "ratio_1_thread": round(base / ours1, 2),
            }
        )
    return {
        "benchmark": "patterns",
        "baseline": "scipy Delaunay + per-cell HalfspaceIntersection (vertices only)",
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version()},
        "repeats": repeats,
        "results": rows,
    }
