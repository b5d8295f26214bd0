"""Islands out of the cutting kernels: ordering and merging of tiny pieces."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from cleave.engine._manifold import Piece


@dataclass(eq=False)
class RawIsland:
    """One connected closed piece: the cell it came from (``-1``: the remainder)."""

    cell: int
    piece: Piece

    @property
    def remainder(self) -> bool:
        """Whether this island is (part of) the unbroken remainder."""
        return self.cell < 0


def order(islands: list[RawIsland]) -> list[RawIsland]:
    """Deterministic order: broken cells by index, then the remainder; within a cell by
    the lexicographic order of the islands' vertex means."""

    def key(isl: RawIsland) -> tuple[int, int, float, float, float]:
        m = isl.piece.positions.mean(axis=0)
        return (int(isl.remainder), isl.cell, float(m[0]), float(m[1]), float(m[2]))

    return sorted(islands, key=key)


def merge_tiny(islands: list[RawIsland], threshold: float, tol: float) -> list[RawIsland]:
    """Merge every island below ``threshold`` volume into the island it touches most
    (most vertices within ``tol``); an island touching none is kept as it is."""
    from cleave.engine._manifold import merge

    live = list(islands)
    while True:
        vols = [isl.piece.volume for isl in live]
        tiny = [i for i, v in enumerate(vols) if v < threshold]
        if not tiny:
            return live
        merged = False
        for i in tiny:
            target = _best_neighbour(live, i, tol)
            if target is None:
                continue
            keep = live[target]
            keep.piece = merge(keep.piece, live[i].piece)
            del live[i]
            merged = True
            break
        if not merged:
            return live


def _best_neighbour(live: list[RawIsland], i: int, tol: float) -> int | None:
    pts = live[i].piece.positions
    lo, hi = pts.min(axis=0) - tol, pts.max(axis=0) + tol
    best, best_count = None, 0
    for j, other in enumerate(live):
        if j == i:
            continue
        q = other.piece.positions
        if np.any(q.max(axis=0) < lo) or np.any(q.min(axis=0) > hi):
            continue
        near = cKDTree(q).query(pts, distance_upper_bound=tol)[0]
        count = int(np.count_nonzero(np.isfinite(near)))
        if count > best_count:
            best, best_count = j, count
    return best
