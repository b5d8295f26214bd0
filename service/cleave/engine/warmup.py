"""Compile (or load from numba's cache) the kernels a first fracture may not reach."""

from __future__ import annotations

import numpy as np

from cleave.engine._manifold import Piece
from cleave.engine._parallel import engine_ready
from cleave.engine.islands import RawIsland, merge_tiny
from cleave.engine.physics import collision_hull, mass_properties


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
    small fragment, the one-mesh mass properties; and start the engine's threads."""
    a = _cube(0.0)
    merge_tiny([RawIsland(0, a), RawIsland(1, _cube(1.0))], 2.0, 1e-9)
    collision_hull(a.positions, 64)
    mass_properties(a.positions, a.triangles, 1.0)
    engine_ready()
