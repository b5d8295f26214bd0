"""Merging touching closed pieces: shared faces cancel, the rest stays closed."""

from __future__ import annotations

import numpy as np

from cleave.engine._manifold import Piece
from cleave.engine.islands.merge import merge_rows
from tests.engine.test_physics import _box


def _piece(
    lo: tuple[float, float, float], hi: tuple[float, float, float], flip_x: bool = False
) -> Piece:
    v, t = _box(np.array(lo, dtype=float), np.array(hi, dtype=float))
    return Piece(
        v, t.astype(np.int64), np.zeros(len(t), dtype=np.int64), np.ones(len(t), dtype=bool)
    )


def _directed_edges(p: Piece) -> list[tuple[int, int]]:
    return [
        (int(a), int(b)) for tri in p.triangles for a, b in zip(tri, np.roll(tri, -1), strict=True)
    ]


def test_two_boxes_sharing_a_face_fuse_into_one_closed_box() -> None:
    a = _piece((0, 0, 0), (1, 1, 1))
    # the same box moved by +x: its x=0 face is a's x=1 face, mirrored (x -> 2 - x keeps
    # the vertex pattern, so the shared face's two triangles coincide reversed)
    v, t = _box(np.array([0.0, 0, 0]), np.array([1.0, 1, 1]))
    v = v.copy()
    v[:, 0] = 2.0 - v[:, 0]
    b = Piece(
        v, t[:, ::-1].astype(np.int64).copy(), np.ones(12, dtype=np.int64), np.ones(12, dtype=bool)
    )
    merged, keep = merge_rows(a, b)
    assert keep is not None and int(keep.sum()) == 20  # the two shared triangles of each
    assert len(merged.positions) == 12
    edges = _directed_edges(merged)
    assert len(set(edges)) == len(edges)  # no edge twice in one direction
    assert all((b_, a_) in set(edges) for a_, b_ in edges)  # closed
    c = merged.positions[merged.triangles]
    vol = np.einsum("ij,ij->i", c[:, 0], np.cross(c[:, 1], c[:, 2])).sum() / 6
    assert np.isclose(vol, 2.0) and np.isclose(merged.volume, 2.0)
    # the kept face IDs are those of the kept rows, a's first
    assert np.array_equal(merged.face_id, np.r_[a.face_id, b.face_id][keep])


def test_boxes_touching_along_an_edge_stay_two_shells() -> None:
    a = _piece((0, 0, 0), (1, 1, 1))
    b = _piece((1, 1, 0), (2, 2, 1))
    merged, keep = merge_rows(a, b)
    assert keep is None
    assert len(merged.triangles) == 24 and len(merged.positions) == 16
    assert np.isclose(merged.volume, 2.0)
