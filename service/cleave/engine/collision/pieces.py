"""Small operations on convex pieces ``(vertices, triangles)``: volume, face planes, the
volume two pieces share, the hull of two within a vertex budget."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from cleave.engine.collision import _collision_kernel as kern
from cleave_geometry import _clip_kernel as clipk
from cleave_geometry import _hull_kernel as hullk
from cleave_geometry.clip import clip_buffers
from cleave_geometry.triangles import cross, enclosed_volume

FloatArray = NDArray[np.float64]
Piece = tuple[FloatArray, NDArray[np.int32]]


def piece_volume(piece: Piece) -> float:
    """The enclosed volume."""
    return enclosed_volume(piece[0], piece[1])


def piece_planes(piece: Piece) -> FloatArray:
    """A convex piece's face planes, pushed out to its vertices' support."""
    verts, tris = piece
    c = verts[np.asarray(tris, dtype=np.int64)]
    n = cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
    length = np.linalg.norm(n, axis=1)
    n = n[length > 0] / length[length > 0, None]
    return np.ascontiguousarray(np.column_stack([n, (verts @ n.T).max(axis=0)]))


def overlap_volume(
    a: Piece,
    b: Piece,
    eps: float,
    buffers: Any = None,
    planes: tuple[FloatArray, FloatArray] | None = None,
) -> float:
    """The volume of the intersection of two convex pieces (``planes``: theirs, when
    known; ``buffers``: :func:`clip_buffers` to reuse)."""
    lo = np.maximum(a[0].min(axis=0), b[0].min(axis=0))
    hi = np.minimum(a[0].max(axis=0), b[0].max(axis=0))
    if not np.all(hi > lo):
        return 0.0
    P, Q, W = buffers if buffers is not None else clip_buffers()
    pa, pb = planes if planes is not None else (piece_planes(a), piece_planes(b))
    nv, nf = clipk.box_into(P, lo, hi)
    status, nv, nf = clipk.clip_all(P, nv, nf, Q, W, np.vstack([pa, pb]), eps)
    return 0.0 if status == clipk.EMPTY else float(clipk.volume(P, nv, nf))


def merged_hull(a: Piece, b: Piece, budget: int, eps: float, buffers: Any) -> Piece | None:
    """The hull of two pieces, within the vertex budget (``None``: no hull)."""
    pts = np.ascontiguousarray(np.vstack([a[0], b[0]]))
    status, vi, tri = hullk.convex_hull(pts, eps)
    if status != hullk.OK:
        return None
    remap = np.full(len(pts), -1, dtype=np.int64)
    remap[vi] = np.arange(len(vi))
    verts, local = kern.reduce_to_budget(pts[vi], remap[tri], budget, eps, buffers)
    return verts, local.astype(np.int32)
