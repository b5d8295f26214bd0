"""Islands out of the cutting kernels: ordering and merging of tiny pieces."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cleave.engine._manifold import Piece
from cleave.engine.attributes.assemble import Attributes
from cleave.engine.islands._islands_kernel import fuse, touching


def merge_rows(a: Piece, b: Piece) -> tuple[Piece, NDArray[np.bool_] | None]:
    """Two touching closed pieces as one: where their cut faces coincide exactly (the
    same triangles, opposite orientation — as the fast kernel makes them) those faces
    cancel and the pieces fuse; otherwise both shells are kept side by side. Also which
    of the stacked triangles (``a``'s then ``b``'s) the merged piece keeps, in order
    (``None``: all of them)."""
    volume = a.volume + b.volume  # the parts are closed; cancelled faces enclose nothing
    pos = np.ascontiguousarray(np.vstack([a.positions, b.positions]), dtype=np.float64)
    tri = np.vstack([a.triangles, b.triangles + len(a.positions)]).astype(np.int64)
    fid = np.concatenate([a.face_id, b.face_id])
    fm = np.concatenate([a.from_mesh, b.from_mesh])
    fused, keep, rep, local = fuse(pos.view(np.uint32), tri, len(a.triangles))
    if fused:
        return Piece(pos[rep], local, fid[keep], fm[keep], volume), keep
    return Piece(pos, tri, fid, fm, volume), None


@dataclass(eq=False)
class RawIsland:
    """One connected closed piece: the cell it came from (``-1``: the remainder)."""

    cell: int
    piece: Piece
    merged: tuple[int, ...] = ()
    attrs: Attributes | None = None
    #: The mean of the piece's vertices and their box ``(2, 3)``, when the kernel
    #: already knows them.
    mean: NDArray[np.float64] | None = None
    box: NDArray[np.float64] | None = None
    #: Per triangle, the cell of the island it came from (``None``: all ``cell``); set
    #: once a tiny island of another cell is merged in.
    triangle_cells: NDArray[np.int64] | None = None

    @property
    def remainder(self) -> bool:
        """Whether this island is (part of) the unbroken remainder."""
        return self.cell < 0

    def cells_of_triangles(self) -> NDArray[np.int64]:
        """Per triangle, the cell of the island it came from (-1: the remainder)."""
        if self.triangle_cells is not None:
            return self.triangle_cells
        return np.full(len(self.piece.triangles), self.cell, dtype=np.int64)


def order(islands: list[RawIsland]) -> list[RawIsland]:
    """Deterministic order: broken cells by index, then the remainder; within a cell by
    the lexicographic order of the islands' vertex means."""

    def key(isl: RawIsland) -> tuple[int, int, float, float, float]:
        m = isl.piece.positions.mean(axis=0) if isl.mean is None else isl.mean
        return (int(isl.remainder), isl.cell, float(m[0]), float(m[1]), float(m[2]))

    return sorted(islands, key=key)


def merge_tiny(islands: list[RawIsland], threshold: float, tol: float) -> list[RawIsland]:
    """Merge every island below ``threshold`` volume into the island it touches most
    (most vertices within ``tol``); an island touching none is kept as it is."""
    live = list(islands)
    vols = [isl.piece.volume for isl in live]
    boxes: list[NDArray[np.float64]] = []
    while True:
        tiny = [i for i, v in enumerate(vols) if v < threshold]
        if not tiny:
            return live
        if not boxes:
            boxes = [_box(isl) for isl in live]
        merged = False
        for i in tiny:
            target = _best_neighbour(live, boxes, i, tol)
            if target is None:
                continue
            keep = live[target]
            cells = np.concatenate([keep.cells_of_triangles(), live[i].cells_of_triangles()])
            keep.piece, rows = merge_rows(keep.piece, live[i].piece)
            keep.triangle_cells = cells if rows is None else cells[rows]
            keep.attrs = merged_attrs(keep.attrs, live[i].attrs, rows)
            keep.merged = (*keep.merged, live[i].cell, *live[i].merged)
            keep.mean = keep.box = None
            boxes[target] = np.array(
                [
                    np.minimum(boxes[target][0], boxes[i][0]),
                    np.maximum(boxes[target][1], boxes[i][1]),
                ]
            )
            vols[target] += vols[i]
            del live[i], boxes[i], vols[i]
            merged = True
            break
        if not merged:
            return live


def merged_attrs(
    a: Attributes | None, b: Attributes | None, rows: NDArray[np.bool_] | None
) -> Attributes | None:
    """The per-triangle attributes of a merged piece from its two parts' (each triangle
    keeps its own: positions are welded exactly, so they are what recomputing gives)."""
    if a is None or b is None:
        return None
    out = tuple(np.concatenate([x, y]) for x, y in zip(a, b, strict=True))
    if rows is not None:
        out = tuple(x[rows] for x in out)
    uvs, nrm, mats, gen = out
    return uvs, nrm, mats, gen


def _box(isl: RawIsland) -> NDArray[np.float64]:
    if isl.box is not None:
        return isl.box
    pos = isl.piece.positions
    return np.array([pos.min(axis=0), pos.max(axis=0)]) if len(pos) else np.full((2, 3), np.nan)


def _best_neighbour(
    live: list[RawIsland], boxes: list[NDArray[np.float64]], i: int, tol: float
) -> int | None:
    """The island sharing the most vertices (within ``tol``) with island ``i``; only
    islands whose boxes (``boxes``, one per island) touch ``i``'s are searched."""
    pts = np.ascontiguousarray(live[i].piece.positions, dtype=np.float64)
    lo, hi = boxes[i][0] - tol, boxes[i][1] + tol
    b = np.asarray(boxes)
    near = np.flatnonzero(np.all(b[:, 1] >= lo, axis=1) & np.all(b[:, 0] <= hi, axis=1))
    best, best_count = None, 0
    for j in near.tolist():
        if j == i:
            continue
        q = np.ascontiguousarray(live[j].piece.positions, dtype=np.float64)
        count = int(touching(q, pts, lo, hi, tol))
        if count > best_count:
            best, best_count = j, count
    return best
