"""The compiled physics kernels against their plain, one-item-at-a-time definitions."""

from __future__ import annotations

import numba as nb
import numpy as np

from cleave.engine.physics._kdop_kernel import (
    _argsort_small,
    kdop,
    kdop_corners,
    kdop_many,
    mass_many,
    piece_sums,
)
from cleave.engine.physics.bodies import (
    _MULT,
    _directions,
    _kdop_corners,
    from_integrals,
    hull_directions,
)


@nb.njit(cache=True)
def _numba_argsort(a: np.ndarray) -> np.ndarray:
    return np.argsort(a)


def test_small_argsort_orders_as_numbas_argsort() -> None:
    rng = np.random.default_rng(0)
    out = np.empty(40, dtype=np.int64)
    for n in range(25):
        for a in (
            rng.normal(size=n),
            rng.integers(0, 3, size=n).astype(np.float64),  # ties
            np.where(rng.random(n) < 0.3, np.nan, rng.normal(size=n)),
        ):
            _argsort_small(a, n, out)
            assert np.array_equal(out[:n], _numba_argsort(a))


def test_mass_many_is_from_integrals_bit_for_bit() -> None:
    rng = np.random.default_rng(1)
    raw = rng.normal(size=(400, 10)) * 10.0 ** rng.integers(-3, 4, size=(400, 1))
    raw[:, 0] = np.abs(raw[:, 0])
    raw[::7, 0] *= -1.0  # no positive volume
    raw[3, 0] = 0.0
    ref = rng.normal(size=(400, 3))
    vol, com, inertia = mass_many(raw, ref, _MULT, 997.0, 2.0)
    for i in range(len(raw)):
        one = from_integrals(raw[i], ref[i], 997.0)
        assert vol[i] == one.volume
        assert com[i].tobytes() == one.center_of_mass.tobytes()
        assert inertia[i].tobytes() == one.inertia.tobytes()


def _reference_sums(
    p: np.ndarray, t: np.ndarray, cut: np.ndarray, dirs: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """One piece's sums, one vertex and one triangle at a time in plain Python."""
    s = p[:, 0:1] * dirs[:, 0] + p[:, 1:2] * dirs[:, 1] + p[:, 2:3] * dirs[:, 2]
    lo, hi = p.min(axis=0), p.max(axis=0)
    c = 0.5 * (lo + hi)
    out = [0.0] * 10
    ext = inner = 0.0
    for r, (i0, i1, i2) in enumerate(t.tolist()):
        q0, q1, q2 = p[i0].tolist(), p[i1].tolist(), p[i2].tolist()
        a = [q1[d] - q0[d] for d in range(3)]
        b = [q2[d] - q0[d] for d in range(3)]
        n = (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
        area = float(0.5 * np.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]))
        if cut[r]:
            inner += area
        else:
            ext += area
        x0, y0, z0 = (q0[d] - c[d] for d in range(3))
        x1, y1, z1 = (q1[d] - c[d] for d in range(3))
        x2, y2, z2 = (q2[d] - c[d] for d in range(3))
        a1, b1, c1 = x1 - x0, y1 - y0, z1 - z0
        a2, b2, c2 = x2 - x0, y2 - y0, z2 - z0
        d0, d1, d2 = b1 * c2 - b2 * c1, a2 * c1 - a1 * c2, a1 * b2 - a2 * b1
        terms = []
        for w0, w1, w2 in ((x0, x1, x2), (y0, y1, y2), (z0, z1, z2)):
            t0 = w0 + w1
            f1 = t0 + w2
            t1 = w0 * w0
            t2 = t1 + w1 * t0
            f2 = t2 + w2 * f1
            f3 = w0 * t1 + w1 * t2 + w2 * f2
            terms.append(
                (f1, f2, f3, f2 + w0 * (f1 + w0), f2 + w1 * (f1 + w1), f2 + w2 * (f1 + w2))
            )
        (
            (f1x, f2x, f3x, g0x, g1x, g2x),
            (_, f2y, f3y, g0y, g1y, g2y),
            (_, f2z, f3z, g0z, g1z, g2z),
        ) = terms
        for j, v in enumerate(
            (
                d0 * f1x,
                d0 * f2x,
                d1 * f2y,
                d2 * f2z,
                d0 * f3x,
                d1 * f3y,
                d2 * f3z,
                d0 * (y0 * g0x + y1 * g1x + y2 * g2x),
                d1 * (z0 * g0y + z1 * g1y + z2 * g2y),
                d2 * (x0 * g0z + x1 * g1z + x2 * g2z),
            )
        ):
            out[j] += v
    size = float(max(hi - lo))
    return np.array(out), c, np.array([ext, inner]), s.max(axis=0), size


def test_piece_sums_are_the_one_at_a_time_sums() -> None:
    """Vectorised blocks (more than one per piece) and support lanes, paired and not."""
    rng = np.random.default_rng(2)
    pieces = []
    for n in (5, 40, 300, 700):
        p = rng.normal(size=(n, 3)) * rng.uniform(0.1, 10.0) + rng.normal(size=3) * 5.0
        t = rng.integers(0, n, size=(2 * n, 3)).astype(np.int32)
        pieces.append((p, t, rng.random(2 * n) < 0.4))
    pos = np.concatenate([p for p, _, _ in pieces])
    voff = np.cumsum([0] + [len(p) for p, _, _ in pieces]).astype(np.int64)
    toff = np.cumsum([0] + [len(t) for _, t, _ in pieces]).astype(np.int64)
    cut = np.concatenate([c for _, _, c in pieces])
    tri = np.concatenate([t for _, t, _ in pieces])
    for dirs in (hull_directions(64), hull_directions(32), hull_directions(8)):
        integ, ref, areas, support, size = piece_sums(pos, tri, cut, voff, toff, dirs)
        for i, (p, t, c) in enumerate(pieces):
            want = _reference_sums(p, t, c, dirs)
            assert integ[i].tobytes() == want[0].tobytes()
            assert ref[i].tobytes() == want[1].tobytes()
            assert areas[i].tobytes() == want[2].tobytes()
            assert support[i].tobytes() == want[3].tobytes()
            assert size[i] == want[4]
        wide = piece_sums(pos, tri.astype(np.int64), cut, voff, toff, dirs)  # int64 rows
        for a, b in zip(wide, (integ, ref, areas, support, size), strict=True):
            assert a.tobytes() == b.tobytes()


def test_kdop_many_is_kdop_row_by_row() -> None:
    rng = np.random.default_rng(3)
    for dirs in (hull_directions(64), hull_directions(20), _directions(100)):
        if len(dirs) == 100:
            triples, inverse = kdop_corners(dirs)
            coef = np.einsum("tcr,qc->tqr", inverse, dirs).min(axis=2)
            coef[np.arange(len(triples))[:, None], triples] = -np.inf
            corners = (triples, inverse, np.argmax(coef, axis=1).astype(np.int64))
        else:
            corners = _kdop_corners(len(dirs))
        k = 1 if len(dirs) == 100 else 12  # one 100-DOP outgrows the first output buffers
        sup = np.empty((k, len(dirs)))
        for i in range(k):
            pts = rng.normal(size=(5000 if k == 1 else 200, 3)) * rng.uniform(0.5, 3.0, size=3)
            if i % 3 == 1:
                pts = np.round(pts)  # shared corners: candidates that coincide
            sup[i] = (pts @ dirs.T).max(axis=0)
        tol = 1e-9 * np.abs(sup).max(axis=1)
        use = np.arange(k) % 4 != 2
        verts, tris, voff, toff = kdop_many(dirs, sup, tol, use, *corners)
        assert voff[-1] == len(verts) and toff[-1] == len(tris)
        if k == 1:
            assert len(verts) > 128 and len(tris) > 256  # past the first buffers
        # the first plane tested only orders the tests: any choice gives the same k-DOP
        anyway = (*corners[:2], np.zeros(len(corners[0]), dtype=np.int64))
        for i in range(k):
            v, t = verts[voff[i] : voff[i + 1]], tris[toff[i] : toff[i + 1]]
            if not use[i]:
                assert len(v) == len(t) == 0
                continue
            one_v, one_t = kdop(dirs, sup[i], float(tol[i]), *corners)
            assert len(v) >= 4 and v.tobytes() == one_v.tobytes()
            assert t.dtype == np.int32 and t.tobytes() == one_t.tobytes()
            any_v, any_t = kdop(dirs, sup[i], float(tol[i]), *anyway)
            assert any_v.tobytes() == one_v.tobytes() and any_t.tobytes() == one_t.tobytes()


def test_hull_kernels_are_the_numpy_definitions() -> None:
    from scipy.spatial import ConvexHull

    from cleave.engine.physics._kdop_kernel import hull_arrays, hull_normals
    from cleave.engine.physics.bodies import _hull_piece

    rng = np.random.default_rng(4)
    for pts in (rng.normal(size=(50, 3)), np.round(rng.normal(size=(60, 3)) * 2)):
        hull = ConvexHull(pts)
        s = hull.simplices
        a, b, c = pts[s[:, 0]], pts[s[:, 1]], pts[s[:, 2]]
        assert hull_normals(pts, s).tobytes() == np.cross(b - a, c - a).tobytes()
        flip = rng.random(len(s)) < 0.5
        verts, tris = hull_arrays(pts, s, flip)
        used = np.unique(s)
        remap = np.full(len(pts), -1, dtype=np.int64)
        remap[used] = np.arange(len(used))
        want = s.copy()
        want[flip] = want[flip][:, ::-1]
        assert verts.tobytes() == pts[used].tobytes()
        assert tris.dtype == np.int32 and np.array_equal(tris, remap[want])
        piece = _hull_piece(pts)
        assert piece is not None and len(piece.vertices) == len(used)
        n = hull_normals(piece.vertices, piece.triangles)
        centroid = piece.vertices.mean(axis=0)
        assert np.all(
            np.einsum("ij,ij->i", n, piece.vertices[piece.triangles[:, 0]] - centroid) > 0
        )
