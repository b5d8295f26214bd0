"""The compiled convex hull and half-space clipper against references (scipy's qhull,
Monte Carlo volumes), on random, degenerate and many-coplanar point sets."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from cleave_geometry import _clip_kernel
from cleave_geometry.clip import clip_box
from cleave_geometry.hull import HULL_FLAT, HULL_OK, convex_hull


def _volume(p: np.ndarray, t: np.ndarray) -> float:
    c = p[t]
    return float(np.einsum("ij,ij->i", c[:, 0], np.cross(c[:, 1], c[:, 2])).sum()) / 6.0


def _closed_and_outward(p: np.ndarray, t: np.ndarray) -> None:
    edges = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    directed = {tuple(e) for e in edges.tolist()}
    assert len(directed) == len(edges)  # no edge used twice in one direction
    assert all((b, a) in directed for a, b in directed)  # every edge has its twin
    c = p[t]
    n = np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
    # every point lies on the inner side of every face
    side = np.einsum("fk,pk->pf", n, p) - np.einsum("fk,fk->f", n, c[:, 0])
    assert side.max() <= 1e-9 * max(1.0, float(np.abs(p).max()))


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("kind", ["gauss", "sphere", "lattice"])
def test_hull_equals_qhull(kind: str, seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 300))
    if kind == "gauss":
        pts = rng.normal(size=(n, 3))
    elif kind == "sphere":
        pts = rng.normal(size=(n, 3))
        pts /= np.linalg.norm(pts, axis=1)[:, None]
    else:  # integer lattice points: duplicates and many coplanar ones
        pts = rng.integers(-2, 3, size=(n, 3)).astype(np.float64)
    status, verts, tris = convex_hull(pts, 1e-12)
    try:
        ref = ConvexHull(pts).volume
    except Exception:  # qhull refuses flat sets too
        ref = 0.0
    if status == HULL_FLAT:
        assert ref < 1e-9
        return
    assert status == HULL_OK
    assert _volume(pts, tris) == pytest.approx(ref, rel=1e-9)
    _closed_and_outward(pts, tris)
    assert set(np.unique(tris).tolist()) == set(verts.tolist())


def test_flat_and_tiny_sets_are_flat() -> None:
    square = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0.5, 0.5, 0]], float)
    assert convex_hull(square, 1e-12)[0] == HULL_FLAT
    assert convex_hull(square[:3], 1e-12)[0] == HULL_FLAT
    line = np.outer(np.linspace(0, 1, 10), [1.0, 2.0, 3.0])
    assert convex_hull(line, 1e-12)[0] == HULL_FLAT


@pytest.mark.parametrize("seed", range(8))
def test_clip_volume_matches_monte_carlo(seed: int) -> None:
    rng = np.random.default_rng(seed)
    k = int(rng.integers(1, 12))
    n = rng.normal(size=(k, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    planes = np.column_stack([n, rng.uniform(-0.3, 0.9, k)])
    lo, hi = -np.ones(3), np.ones(3)
    verts, tris, vol = clip_box(lo, hi, planes, 1e-12)
    x = rng.uniform(-1, 1, size=(400_000, 3))
    inside = np.all(x @ planes[:, :3].T <= planes[:, 3], axis=1).mean() * 8.0
    assert vol == pytest.approx(inside, abs=0.03)
    if vol > 0:
        assert _volume(verts, tris) == pytest.approx(vol, rel=1e-9)
        _closed_and_outward(verts, tris)
        # every vertex satisfies every plane (and the box)
        assert (verts @ planes[:, :3].T - planes[:, 3]).max() <= 1e-9
        assert np.all(verts >= lo - 1e-12) and np.all(verts <= hi + 1e-12)


def test_clip_by_a_plane_through_vertices_and_away() -> None:
    lo, hi = np.zeros(3), np.ones(3)
    # a plane through four vertices (the diagonal): exactly half the cube
    diag = np.array([[1.0, -1.0, 0.0, 0.0]]) / np.array([[2**0.5, 2**0.5, 1, 1]])
    _, _, vol = clip_box(lo, hi, diag, 1e-12)
    assert vol == pytest.approx(0.5, rel=1e-12)
    # a plane missing the box keeps it; one beyond it empties it
    assert clip_box(lo, hi, np.array([[1.0, 0, 0, 2.0]]), 1e-12)[2] == pytest.approx(1.0)
    assert clip_box(lo, hi, np.array([[1.0, 0, 0, -1.0]]), 1e-12)[2] == 0.0


def test_clip_keeps_face_records_and_gives_the_cap_its_own() -> None:
    # The face record can be any row: here one label per face, as the Voronoi kernel keeps.
    box = _clip_kernel.poly_buffers()
    nv, nf = _clip_kernel.box_into(box, np.zeros(3), np.ones(3))
    labels = np.zeros((256, 1), dtype=np.int64)
    labels[:nf, 0] = np.arange(10, 10 + nf)
    P = (box[0], box[1], box[2], labels)
    Q = (*_clip_kernel.poly_buffers()[:3], np.zeros((256, 1), dtype=np.int64))
    W = _clip_kernel.work_buffers()
    cap = np.array([99], dtype=np.int64)
    corner = (1.0 / 3**0.5, 1.0 / 3**0.5, 1.0 / 3**0.5, 2.5 / 3**0.5)  # cuts off (1, 1, 1)
    status, nv2, nf2 = _clip_kernel.clip_face_records(P, nv, nf, Q, W, corner, cap, 1e-12)
    assert (status, nv2, nf2) == (_clip_kernel.CHANGED, 10, 7)
    assert sorted(Q[3][:nf2, 0].tolist()) == [10, 11, 12, 13, 14, 15, 99]
    FS, FV = Q[1], Q[2]
    capped = int(np.flatnonzero(Q[3][:nf2, 0] == 99)[0])
    ring = Q[0][FV[FS[capped] : FS[capped + 1]]]
    assert len(ring) == 3 and np.allclose(ring.sum(axis=1), 2.5)
    assert _clip_kernel.volume(Q, nv2, nf2) == pytest.approx(1.0 - 1.0 / 48.0, rel=1e-12)
    # a plane missing the cube leaves it (and Q) alone; one beyond it empties it
    away = (1.0, 0.0, 0.0, 2.0)
    assert _clip_kernel.clip_face_records(P, nv, nf, Q, W, away, cap, 1e-12) == (
        _clip_kernel.UNCHANGED,
        nv,
        nf,
    )
    beyond = (1.0, 0.0, 0.0, -1.0)
    assert _clip_kernel.clip_face_records(P, nv, nf, Q, W, beyond, cap, 1e-12)[0] == (
        _clip_kernel.EMPTY
    )
