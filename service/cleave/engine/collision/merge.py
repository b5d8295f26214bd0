"""Greedy merging of one fragment's convex shapes down to ``max_hulls``.

Candidate pairs (boxes touching) are ranked by the volume their common box adds (cheap);
the best is evaluated exactly when it comes up (the volume its hull adds to their union)
and put back if no longer the best. A merge whose hull would reach another fragment's
shape (an *obstacle*) is never made. The boxes live in arrays, so a new piece is tested
against all others at once.
"""

from __future__ import annotations

import heapq

import numpy as np
from numpy.typing import NDArray

from cleave.engine.collision.pieces import (
    Piece,
    merged_hull,
    overlap_volume,
    piece_planes,
    piece_volume,
)
from cleave_geometry.clip import clip_buffers

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
_Entry = tuple[float, bool, int, int]


def _bounds(pieces: list[Piece]) -> tuple[FloatArray, FloatArray]:
    lo = np.array([p[0].min(axis=0) for p in pieces], dtype=np.float64).reshape(-1, 3)
    hi = np.array([p[0].max(axis=0) for p in pieces], dtype=np.float64).reshape(-1, 3)
    return lo, hi


class _Merger:
    """The live pieces (by id; a merge makes a new id), their boxes and volumes, and the
    heap of candidate pairs ``(added volume, exact, i, k)`` with ``i < k``."""

    def __init__(self, pieces: list[Piece], obstacles: list[Piece], budget: int, eps: float):
        n = len(pieces)
        self.live: dict[int, Piece] = dict(enumerate(pieces))
        self.vol = np.zeros(2 * n)
        self.vol[:n] = [piece_volume(p) for p in pieces]
        self.lo, self.hi = np.zeros((2 * n, 3)), np.zeros((2 * n, 3))
        self.lo[:n], self.hi[:n] = _bounds(pieces)
        self.obstacles = obstacles
        self.obs_lo, self.obs_hi = _bounds(obstacles)
        self.planes: dict[int, FloatArray] = {}
        self.obs_planes: dict[int, FloatArray] = {}
        self.budget, self.eps = budget, eps
        self.buffers = clip_buffers()
        self.fresh = n
        self.pad = 1e-6 * self.size()
        self.heap: list[_Entry] = []

    def size(self) -> float:
        """The largest box extent of every piece made so far (live or not)."""
        return float(np.max(self.hi[: self.fresh] - self.lo[: self.fresh]))

    def _push(self, i: IntArray, k: IntArray) -> None:
        """Rank the pairs ``(i, k)`` (``i < k``) by the volume their box adds."""
        ext = np.maximum(self.hi[i], self.hi[k]) - np.minimum(self.lo[i], self.lo[k])
        added = (ext[:, 0] * ext[:, 1]) * ext[:, 2] - self.vol[i] - self.vol[k]
        for entry in zip(added.tolist(), i.tolist(), k.tolist(), strict=True):
            heapq.heappush(self.heap, (entry[0], False, entry[1], entry[2]))

    def consider_all(self) -> None:
        """Every pair of live pieces whose boxes touch (within ``pad``)."""
        ids = np.array(sorted(self.live), dtype=np.int64)
        lo, hi = self.lo[ids], self.hi[ids]
        touch = np.all(hi[:, None] >= lo[None] - self.pad, axis=2) & np.all(
            hi[None] >= lo[:, None] - self.pad, axis=2
        )
        x, y = np.nonzero(np.triu(touch, 1))
        self._push(ids[x], ids[y])

    def consider_new(self, new: int) -> None:
        """The pairs of piece ``new`` with every other live piece whose box it touches."""
        others = np.array(sorted(i for i in self.live if i != new), dtype=np.int64)
        touch = np.all(self.hi[others] >= self.lo[new] - self.pad, axis=1) & np.all(
            self.hi[new] >= self.lo[others] - self.pad, axis=1
        )
        sel = others[touch]
        self._push(sel, np.full(len(sel), new, dtype=np.int64))

    def _planes(self, i: int) -> FloatArray:
        if i not in self.planes:
            self.planes[i] = piece_planes(self.live[i])
        return self.planes[i]

    def blocked(self, piece: Piece) -> bool:
        """Whether the piece would overlap another fragment's shape."""
        if not self.obstacles:
            return False
        lo, hi = piece[0].min(axis=0), piece[0].max(axis=0)
        inset = -self.pad
        near = np.all(hi >= self.obs_lo - inset, axis=1) & np.all(self.obs_hi >= lo - inset, axis=1)
        own = piece_planes(piece)
        for o in np.flatnonzero(near).tolist():
            if o not in self.obs_planes:
                self.obs_planes[o] = piece_planes(self.obstacles[o])
            planes = (own, self.obs_planes[o])
            if overlap_volume(piece, self.obstacles[o], self.eps, self.buffers, planes) > 0:
                return True
        return False

    def step(self) -> bool:
        """Make the cheapest allowed merge; False when none is left."""
        while self.heap:
            _, exact, i, k = heapq.heappop(self.heap)
            if i not in self.live or k not in self.live:
                continue
            piece = merged_hull(self.live[i], self.live[k], self.budget, self.eps, self.buffers)
            if piece is None or self.blocked(piece):
                continue
            added = piece_volume(piece) - self.vol[i] - self.vol[k]
            planes = (self._planes(i), self._planes(k))
            added += overlap_volume(self.live[i], self.live[k], self.eps, self.buffers, planes)
            if not exact and self.heap and added > self.heap[0][0]:
                heapq.heappush(self.heap, (float(added), True, i, k))
                continue
            self.replace(i, k, piece)
            return True
        return False

    def replace(self, i: int, k: int, piece: Piece) -> None:
        """Pieces ``i`` and ``k`` become ``piece`` (a new id)."""
        del self.live[i], self.live[k]
        new = self.fresh
        self.fresh += 1
        self.live[new] = piece
        self.vol[new] = piece_volume(piece)
        self.lo[new], self.hi[new] = piece[0].min(axis=0), piece[0].max(axis=0)
        self.consider_new(new)


def merge_shapes(
    pieces: list[Piece],
    max_hulls: int,
    budget: int,
    eps: float,
    obstacles: list[Piece] | None = None,
) -> list[Piece]:
    """Merge neighbouring pieces (boxes touching), cheapest first (the merged hull adds
    the least volume), until at most ``max_hulls`` remain; no merged hull reaches into
    ``obstacles`` (other fragments' shapes), so a fragment may keep more when every
    remaining merge would."""
    if len(pieces) <= max_hulls:
        return pieces
    m = _Merger(pieces, obstacles or [], budget, eps)
    m.consider_all()
    while len(m.live) > max_hulls:
        if not m.step():
            if m.pad > 1e3 * m.size():
                break
            m.pad *= 10.0  # no touching pair left: widen the neighbourhood
            m.consider_all()
    return [m.live[i] for i in sorted(m.live)]
