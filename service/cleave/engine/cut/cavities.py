"""Cavities of cut pieces: a hollow mesh cut into cells leaves, wherever a cavity lies
wholly inside one piece, the cavity's (inward) shell as a closed component of its own,
of negative volume. Both cutting kernels split pieces into connected components, so
each such shell is put back into the island of the same cell that encloses it."""

from __future__ import annotations

import numpy as np

from cleave.engine.islands.merge import RawIsland, merge_rows, merged_attrs
from cleave.errors import FractureError
from cleave.prep.nesting import containers


class CavityError(FractureError):
    """A cavity shell lies in no island of its cell (the cut is inconsistent)."""


def attach_cavities(islands: list[RawIsland], tolerance: float) -> list[RawIsland]:
    """``islands`` with every one of negative volume (a cavity shell) merged into the
    innermost island of its cell around it; the order of the others is kept. Slivers
    of at most ``tolerance`` volume (boolean noise) with none around them are left to
    the tiny-island merge; a larger cavity with none is a :class:`CavityError`."""
    if all(isl.piece.volume >= 0 for isl in islands):
        return islands
    volumes = np.array([isl.piece.volume for isl in islands], dtype=np.float64)
    cells = np.array([isl.cell for isl in islands], dtype=np.int64)
    home = _homes(islands, volumes, cells)
    for j in np.flatnonzero(volumes < 0).tolist():
        k = int(home[j])
        if k < 0 and -volumes[j] > tolerance:
            raise CavityError(f"a cavity of cell {int(cells[j])} lies in no piece of it")
        if k >= 0:
            _absorb(islands[k], islands[j])
    return [isl for i, isl in enumerate(islands) if volumes[i] >= 0 or home[i] < 0]


def _homes(islands: list[RawIsland], volumes: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """For each island, the innermost island of its cell around it (-1: none), for the
    cells that have cavity shells."""
    home = np.full(len(islands), -1, dtype=np.int64)
    for cell in np.unique(cells[volumes < 0]).tolist():
        rows = np.flatnonzero(cells == cell)
        shells = [(islands[i].piece.positions, islands[i].piece.triangles) for i in rows]
        found = containers(shells, volumes[rows])
        home[rows] = np.where(found >= 0, rows[np.maximum(found, 0)], -1)
    return home


def _absorb(host: RawIsland, hole: RawIsland) -> None:
    """Merge the cavity shell ``hole`` into the island ``host`` around it."""
    cells_of = np.concatenate([host.cells_of_triangles(), hole.cells_of_triangles()])
    host.piece, rows_kept = merge_rows(host.piece, hole.piece)
    if host.triangle_cells is not None or hole.cell != host.cell:
        host.triangle_cells = cells_of if rows_kept is None else cells_of[rows_kept]
    host.attrs = merged_attrs(host.attrs, hole.attrs, rows_kept)
    host.mean = host.box = None
