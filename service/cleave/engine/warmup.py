"""Compile (or load from numba's on-disk cache) every kernel the service runs.

numba compiles a kernel the first time it is called and keeps the machine code in
``__pycache__``; on a fresh checkout that first compile takes minutes. :func:`compile_all`
does it step by step, saying what it does, so that ``make setup`` (``cleave warm``) pays
it once, before any server or test starts; later runs load the cache in seconds.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar

import numpy as np

from cleave.engine._manifold import Piece
from cleave.engine._parallel import engine_ready
from cleave.engine.collision import _collision_kernel as collision_kernel
from cleave.engine.collision.shapes import separate_neighbours
from cleave.engine.islands.merge import RawIsland, merge_tiny
from cleave.engine.physics.bodies import collision_hull, mass_properties
from cleave.engine.placement._align_kernel import squared_distances, triangle_distances
from cleave.engine.source.inside import inside_surface
from cleave.prep.model import PreparedMesh
from cleave_patterns import Pattern

Progress = Callable[[str], None]
T = TypeVar("T")


def _cube(x0: float) -> Piece:
    v = np.array([[x0 + i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=float)
    t = np.array(
        [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
         [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]],
        dtype=np.int64,
    )  # fmt: skip
    n = len(t)
    return Piece(v, t, np.zeros(n, dtype=np.int64), np.ones(n, dtype=bool))


def warm_kernels() -> None:
    """Run what a fracture may not reach: a tiny-island merge, the exact hull of a
    small fragment, the one-mesh mass properties, the inward normal's search (the first
    fracture passes a direction), point-in-mesh queries, the plane that parts two
    islands' shapes, the in-planes test of a decomposition's inner corners; and start
    the engine's threads."""
    a = _cube(0.0)
    b = _cube(0.5)
    shapes = [[(p.positions, p.triangles.astype(np.int32))] for p in (a, b)]
    separate_neighbours(shapes, [(0, 1)], 64, 1e-9)
    products = np.ascontiguousarray(a.positions @ a.positions[:4].T)
    collision_kernel.in_planes_pairs(products, np.zeros(4), np.array([0, 4]), 1e-9)
    corners = np.ascontiguousarray(a.positions[a.triangles])
    squared_distances(corners.mean(axis=1), np.zeros(3))
    triangle_distances(np.zeros(3), corners)
    inside_surface(a.positions, a.triangles, np.full((20, 3), 0.5))  # binned and direct
    inside_surface(a.positions, a.triangles, np.full((1, 3), 0.5))
    merge_tiny([RawIsland(0, a), RawIsland(1, _cube(1.0))], 2.0, 1e-9)
    collision_hull(a.positions, 64)
    mass_properties(a.positions, a.triangles, 1.0)
    engine_ready()


def first_fracture(mesh: PreparedMesh, pattern: Pattern) -> int:
    """Fracture ``mesh`` once from the top of its box and write the GLB: every stage's
    kernels; the number of fragments."""
    from cleave.engine.fracture import fracture
    from cleave.engine.request import FractureRequest

    lo, hi = np.asarray(mesh.bounds, dtype=np.float64)
    impact = (float(0.5 * (lo[0] + hi[0])), float(0.5 * (lo[1] + hi[1])), float(hi[2]))
    result = fracture(mesh, pattern, FractureRequest(impact, (0.0, 0.0, -1.0), None, None, 0))
    result.to_glb()
    return len(result.fragments)


def parts_fracture(mesh: PreparedMesh) -> int:
    """Fracture ``mesh`` into 1000 cells from the top of its box, for the kernels of a
    triangle cut in parts (its join) that a small mesh never reaches: ``mesh`` needs
    some 20,000 triangles. The number of fragments."""
    from cleave_patterns import build

    return first_fracture(mesh, build("uniform-1000"))


def compile_all(
    mesh_bytes: bytes, filename: str, say: Progress, fine_bytes: bytes | None = None
) -> dict[str, float]:
    """Generate a pattern, prepare ``mesh_bytes``, fracture it and run the rest, each step
    announced through ``say`` and timed; the seconds each step took. ``fine_bytes``: a
    mesh of some 20,000 triangles for :func:`parts_fracture`."""
    from cleave.prep import prepare_mesh
    from cleave_patterns import build

    seconds: dict[str, float] = {}

    def step(name: str, what: str, fn: Callable[[], T]) -> T:
        say(f"{what} ...")
        t = time.perf_counter()
        out = fn()
        seconds[name] = round(time.perf_counter() - t, 2)
        say(f"{what}: {seconds[name]:.1f} s")
        return out

    pattern = step(
        "pattern",
        "patterns: generating uniform-64 (the Voronoi kernel)",
        lambda: build("uniform-64"),
    )
    mesh = step("prepare", f"preparation: {filename}", lambda: prepare_mesh(mesh_bytes, filename))
    step("fracture", "engine: a first fracture (cut, islands, physics, shapes, GLB)",
         lambda: first_fracture(mesh, pattern))  # fmt: skip
    if fine_bytes is not None:
        fine = step(
            "prepare_fine",
            "preparation: a finer mesh",
            lambda: prepare_mesh(fine_bytes, "fine.obj"),
        )
        step(
            "fracture_parts",
            "engine: a fracture cut in parts (1000 cells)",
            lambda: parts_fracture(fine),
        )
    step("rest", "engine: tiny-island merge, hull, mass, shapes' planes", warm_kernels)
    return seconds
