"""Unit tests of the fast cut's compiled region kernels: the certified ear clipper, the
batched region triangulation (ear clipping + manifold3d fallback), the loop walk, the
Voronoi vertex welding and face boxes, and the cut kernel's open-addressing key table.

Validity of a triangulation is checked exactly (Python integers or fractions of the
float coordinates): every triangle strictly counter-clockwise, and the triangles' edge
chain equal to the polygon's boundary (each boundary edge used once in its direction,
every other edge once in each direction). Together these imply the triangles cover the
polygon exactly once; the summed signed area is checked against the polygon's as well.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from cleave.engine.cut import _cap_kernel as capk
from cleave.engine.cut import _cut_kernel as ck
from cleave.engine.cut import _walk_kernel as wk
from cleave.engine.cut import walk as _walk_mod
from cleave.engine.cut._walk_earcut import earclip
from cleave.engine.cut.walk import EAR_MAX, triangulate_regions

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]
Num = int | Fraction

FAST = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# --------------------------------------------------------------------------- helpers


def _exact(pts: FloatArray) -> list[tuple[Num, Num]]:
    """The points' exact values (integers when integral, else fractions of the floats)."""
    out: list[tuple[Num, Num]] = []
    for x, y in pts.tolist():
        ex: Num = int(x) if float(x).is_integer() else Fraction(x)
        ey: Num = int(y) if float(y).is_integer() else Fraction(y)
        out.append((ex, ey))
    return out


def _orient2(p: Sequence[tuple[Num, Num]], a: int, b: int, c: int) -> Num:
    """Twice the signed area of triangle (a, b, c), exactly."""
    (ax, ay), (bx, by), (cx, cy) = p[a], p[b], p[c]
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


def _area2(p: Sequence[tuple[Num, Num]], loop: Sequence[int]) -> Num:
    """Twice the signed area of the closed loop (indices into ``p``), exactly."""
    s: Num = 0
    for i, a in enumerate(loop):
        b = loop[(i + 1) % len(loop)]
        s += p[a][0] * p[b][1] - p[b][0] * p[a][1]
    return s


def _check_chain(tris: Sequence[Sequence[int]], loops: Sequence[Sequence[int]]) -> None:
    """The triangles' directed edges: every loop edge once in its direction, every other
    edge once in each direction (so their boundary is the loops')."""
    edges: Counter[tuple[int, int]] = Counter()
    for t in tris:
        for i in range(3):
            edges[(int(t[i]), int(t[(i + 1) % 3]))] += 1
    bnd = {(int(lp[i]), int(lp[(i + 1) % len(lp)])) for lp in loops for i in range(len(lp))}
    assert all(v == 1 for v in edges.values()), "a directed edge is used twice"
    assert bnd <= set(edges), "a boundary edge is not used"
    inner = [e for e in edges if e not in bnd]
    assert all((b, a) in edges for a, b in inner), "an inner edge has no opposite"


def _check_polygon_triangulation(pts: FloatArray, tris: IntArray, s0: int = 0) -> None:
    """``tris`` (indices into ``pts``) is a valid triangulation of ``pts[s0:]``."""
    n = pts.shape[0] - s0
    p = _exact(pts)
    assert tris.shape == (n - 2, 3)
    assert tris.min() >= s0 and tris.max() < s0 + n
    for a, b, c in tris.tolist():
        assert _orient2(p, a, b, c) > 0, f"triangle {(a, b, c)} is not counter-clockwise"
    loop = list(range(s0, s0 + n))
    _check_chain(tris.tolist(), [loop])
    assert sum(_orient2(p, a, b, c) for a, b, c in tris.tolist()) == _area2(p, loop)


def _clip(pts: FloatArray) -> IntArray | None:
    """:func:`earclip` of the whole array: its triangles, or None when it gives up."""
    pts = np.ascontiguousarray(pts, dtype=np.float64)
    n = pts.shape[0]
    out = np.full((max(n, 1), 3), -1, dtype=np.int64)
    if not earclip(pts, 0, n, out, 0):
        return None
    return out[: n - 2].copy()


def _star(angles: Sequence[int], radii: Sequence[int], steps: int) -> FloatArray:
    """A star-shaped polygon on the integer grid: vertex i at angle ``2π angles[i] /
    steps``, radius ``radii[i]`` (rounded), counter-clockwise."""
    pts = []
    for a, r in zip(sorted(angles), radii, strict=True):
        t = 2.0 * math.pi * a / steps
        pts.append((round(r * math.cos(t)), round(r * math.sin(t))))
    return np.array(pts, dtype=np.float64)


def _comb(heights: Sequence[int]) -> FloatArray:
    """A comb (integer coordinates, counter-clockwise): a base bar with upward teeth."""
    k = len(heights)
    top: list[tuple[int, int]] = []
    for i in reversed(range(k)):
        top += [(4 * i + 2, 2), (4 * i + 1, 2 + heights[i]), (4 * i, 2)]
    return np.array([(0, 0), (4 * k, 0), (4 * k, 2), *top], dtype=np.float64)


def _spiral(turns: float, per_turn: int, scale: int = 1000) -> FloatArray:
    """A thick spiral strip (integer coordinates, counter-clockwise)."""
    m = max(4, int(turns * per_turn))
    t = np.linspace(0.0, 2.0 * np.pi * turns, m)
    outer = np.column_stack([(1 + t) * np.cos(t), (1 + t) * np.sin(t)])
    inner = np.column_stack([(1.5 + t) * np.cos(t), (1.5 + t) * np.sin(t)])[::-1]
    pts = np.rint(np.vstack([outer, inner]) * scale)
    if _area2(_exact(pts), range(len(pts))) < 0:
        pts = pts[::-1]
    return np.ascontiguousarray(pts)


def _transform(pts: FloatArray, theta: float, scale_exp: int, offset: FloatArray) -> FloatArray:
    """Rotated, scaled and moved (floating point: the exact checks use the results)."""
    c, s = math.cos(theta), math.sin(theta)
    rot = np.array([[c, -s], [s, c]])
    return np.ascontiguousarray(pts @ rot.T * 10.0**scale_exp + offset)


def _is_simple(pts: FloatArray) -> bool:
    """Exact O(n²) check that no two non-adjacent edges of the loop meet."""
    p = _exact(pts)
    n = len(p)

    def side(a: int, b: int, c: int) -> int:
        v = _orient2(p, a, b, c)
        return (v > 0) - (v < 0)

    def on_seg(a: int, b: int, c: int) -> bool:
        return min(p[a][0], p[b][0]) <= p[c][0] <= max(p[a][0], p[b][0]) and min(
            p[a][1], p[b][1]
        ) <= p[c][1] <= max(p[a][1], p[b][1])

    for i in range(n):
        a, b = i, (i + 1) % n
        for j in range(i + 1, n):
            c, d = j, (j + 1) % n
            if len({a, b, c, d}) < 4:
                continue
            d1, d2, d3, d4 = side(a, b, c), side(a, b, d), side(c, d, a), side(c, d, b)
            if d1 * d2 < 0 and d3 * d4 < 0:
                return False
            if (d1 == 0 and on_seg(a, b, c)) or (d2 == 0 and on_seg(a, b, d)):
                return False
            if (d3 == 0 and on_seg(c, d, a)) or (d4 == 0 and on_seg(c, d, b)):
                return False
    return True


# --------------------------------------------------------------------------- ear clipper

star_polygons = st.integers(3, 48).flatmap(
    lambda n: st.tuples(
        st.lists(st.integers(0, 719), min_size=n, max_size=n, unique=True),
        st.lists(st.integers(200, 100_000), min_size=n, max_size=n),
    )
)


@FAST
@given(star_polygons)
def test_earclip_star_polygons_are_triangulated_exactly(data: tuple[list[int], list[int]]) -> None:
    angles, radii = data
    pts = _star(angles, radii, 720)
    # a gap over a half turn can fold the star (rounding to the grid too)
    assume(_is_simple(pts) and _area2(_exact(pts), range(len(pts))) > 0)
    tris = _clip(pts)
    if tris is None:
        # allowed only for degenerate input: three consecutive collinear points
        p = _exact(pts)
        n = len(p)
        assert any(_orient2(p, (i - 1) % n, i, (i + 1) % n) == 0 for i in range(n))
        return
    _check_polygon_triangulation(pts, tris)


@FAST
@given(st.integers(3, 64), st.integers(-6, 6), st.floats(0, 2 * math.pi))
def test_earclip_convex_polygons_never_give_up(n: int, scale_exp: int, theta: float) -> None:
    t = 2.0 * np.pi * np.arange(n) / n + theta
    pts = np.column_stack([np.cos(t), np.sin(t)]) * 10.0**scale_exp + [3.0, -7.0]
    tris = _clip(pts)
    assert tris is not None
    _check_polygon_triangulation(pts, tris)


@FAST
@given(st.lists(st.integers(1, 40), min_size=1, max_size=40))
def test_earclip_combs(heights: list[int]) -> None:
    pts = _comb(heights)
    tris = _clip(pts)
    assert tris is not None  # integer, general-position teeth: an ear always exists
    _check_polygon_triangulation(pts, tris)


@pytest.mark.parametrize(("turns", "per_turn"), [(1.0, 32), (1.7, 48), (2.5, 40), (3.0, 64)])
def test_earclip_spirals(turns: float, per_turn: int) -> None:
    pts = _spiral(turns, per_turn)
    assert _is_simple(pts)
    tris = _clip(pts)
    assert tris is not None
    _check_polygon_triangulation(pts, tris)


@FAST
@given(
    st.sampled_from(["comb", "spiral", "star"]),
    st.integers(0, 10_000),
    st.floats(0, 2 * math.pi),
    st.integers(-5, 5),
    st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)),
)
def test_earclip_transformed_polygons_are_valid_when_clipped(
    kind: str, seed: int, theta: float, scale_exp: int, offset: tuple[float, float]
) -> None:
    """Rotated, scaled, far-moved copies (floating-point coordinates, the exact checks on
    the values the clipper sees): any triangulation it returns is valid."""
    rng = np.random.default_rng(seed)
    if kind == "comb":
        base = _comb(rng.integers(1, 30, size=int(rng.integers(1, 20))).tolist())
    elif kind == "spiral":
        base = _spiral(1.0 + 2.0 * rng.random(), 40)
    else:
        n = int(rng.integers(3, 40))
        base = _star(rng.choice(720, n, replace=False).tolist(), [1000] * n, 720)
    pts = _transform(base, theta, scale_exp, np.array(offset))
    tris = _clip(pts)
    if tris is not None:
        _check_polygon_triangulation(pts, tris)


@FAST
@given(star_polygons, st.integers(0, 10_000), st.sampled_from(["mid", "near", "dup", "twin"]))
def test_earclip_collinear_and_duplicate_points(
    data: tuple[list[int], list[int]], seed: int, how: str
) -> None:
    """Exactly collinear or near-collinear inserted vertices, exact or near duplicates:
    the clipper may give up (the caller falls back), but a result is valid; an exact
    consecutive duplicate (a zero-length edge) can only be given up on."""
    angles, radii = data
    pts = _star(angles, radii, 720) * 2  # even coordinates: exact midpoints
    assume(_is_simple(pts) and _area2(_exact(pts), range(len(pts))) > 0)
    rng = np.random.default_rng(seed)
    n = len(pts)
    k = int(rng.integers(0, n))
    a, b = pts[k], pts[(k + 1) % n]
    if how == "mid":
        new = 0.5 * (a + b)
    elif how == "near":
        new = 0.5 * (a + b) + rng.choice([-1.0, 1.0], size=2)
    elif how == "dup":
        new = a.copy()
    else:
        new = a + rng.choice([-1.0, 1.0], size=2)
    pts = np.insert(pts, k + 1, new, axis=0)
    assume(how == "dup" or _is_simple(pts))
    tris = _clip(pts)
    if how == "dup":
        assert tris is None
    elif tris is not None:
        _check_polygon_triangulation(pts, tris)


@FAST
@given(star_polygons)
def test_earclip_refuses_clockwise_polygons(data: tuple[list[int], list[int]]) -> None:
    """A clockwise loop has no triangulation into counter-clockwise triangles with its
    boundary: the clipper must give up (and the caller use manifold3d)."""
    pts = _star(*data, 720)
    # not a star about the origin (a gap over a half turn), or folded
    assume(_is_simple(pts) and _area2(_exact(pts), range(len(pts))) > 0)
    assert _clip(np.ascontiguousarray(pts[::-1])) is None
    assert _clip(_comb(data[1][:10])[::-1]) is None


def test_earclip_small_cases_and_offsets() -> None:
    tri = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    assert _clip(tri) is not None
    assert _clip(tri[::-1]) is None
    assert _clip(tri[:2]) is None
    assert _clip(np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])) is None  # flat
    # a polygon in the middle of a larger point array, written at row q0 of ``out``
    poly = _comb([3, 5, 2])
    pts = np.ascontiguousarray(np.vstack([np.full((5, 2), 99.0), poly, np.full((4, 2), -9.0)]))
    n = len(poly)
    out = np.full((n + 10, 3), -7, dtype=np.int64)
    assert earclip(pts, 5, n, out, 3)
    assert np.all(out[:3] == -7) and np.all(out[3 + n - 2 :] == -7)
    _check_polygon_triangulation(pts[: 5 + n], out[3 : 3 + n - 2], s0=5)


# ------------------------------------------------------------------ region triangulation


def _frame(normal: Sequence[float]) -> tuple[FloatArray, FloatArray, FloatArray]:
    """An orthonormal right-handed (u, v, n) for ``normal``."""
    nrm = np.asarray(normal, dtype=np.float64)
    nrm = nrm / np.linalg.norm(nrm)
    helper = np.array([1.0, 0.0, 0.0]) if abs(nrm[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(helper, nrm)
    u /= np.linalg.norm(u)
    return u, np.cross(nrm, u), nrm


class _Regions:
    """Regions for :func:`triangulate_regions`: loops of 2D points placed in 3D planes."""

    def __init__(self) -> None:
        self.kpos: list[FloatArray] = []
        self.loop_keys: list[int] = []
        self.loop_off = [0]
        self.region_loop_off = [0]
        self.normals: list[FloatArray] = []
        self.loops2d: list[list[list[int]]] = []
        self.pts2d: dict[int, tuple[float, float]] = {}

    def add(self, loops: Sequence[FloatArray], normal: Sequence[float] = (0, 0, 1)) -> None:
        u, v, n = _frame(normal)
        origin = np.array([0.3, -1.2, 2.0])
        region: list[list[int]] = []
        for lp in loops:
            keys = []
            for x, y in np.asarray(lp, dtype=np.float64).tolist():
                k = len(self.kpos)
                self.kpos.append(origin + x * u + y * v)
                self.pts2d[k] = (x, y)
                keys.append(k)
            self.loop_keys += keys
            self.loop_off.append(len(self.loop_keys))
            region.append(keys)
        self.region_loop_off.append(len(self.loop_off) - 1)
        self.normals.append(n)
        self.loops2d.append(region)

    def arrays(self) -> tuple[IntArray, IntArray, IntArray, FloatArray, FloatArray]:
        return (
            np.array(self.loop_keys, dtype=np.int64),
            np.array(self.loop_off, dtype=np.int64),
            np.array(self.region_loop_off, dtype=np.int64),
            np.array(self.kpos, dtype=np.float64).reshape(-1, 3),
            np.array(self.normals, dtype=np.float64).reshape(-1, 3),
        )

    def run(self) -> tuple[IntArray, IntArray]:
        return triangulate_regions(*self.arrays())

    def check(self, tri: IntArray, off: IntArray, degenerate: set[int] | None = None) -> None:
        """Every region's triangles: its own keys, counter-clockwise (exact, in the
        region's 2D coordinates; not clockwise for the regions ``degenerate``, whose
        loops have coincident points), the loops' boundary, the loops' area."""
        assert off.shape == (len(self.loops2d) + 1,) and off[0] == 0 and off[-1] == len(tri)
        p: dict[int, tuple[Num, Num]] = {}
        for k, (x, y) in self.pts2d.items():
            p[k] = _exact(np.array([[x, y]]))[0]
        pl = [p.get(i, (0, 0)) for i in range(max(p) + 1)]
        for r, loops in enumerate(self.loops2d):
            strict = not (degenerate and r in degenerate)
            _check_region(pl, tri[off[r] : off[r + 1]].tolist(), loops, strict)


def _check_region(
    pl: list[tuple[Num, Num]], t: list[list[int]], loops: list[list[int]], strict: bool
) -> None:
    """One region's triangles: its own keys, Euler's count, counter-clockwise (or not
    clockwise unless ``strict``), the loops' boundary and area."""
    own = {k for lp in loops for k in lp}
    assert {k for q in t for k in q} <= own
    n_pts = sum(len(lp) for lp in loops)
    outer = sum(1 for lp in loops if _area2(pl, lp) > 0)
    holes = len(loops) - outer
    assert len(t) == n_pts + 2 * holes - 2 * outer  # Euler, for disjoint pieces
    for a, b, c in t:
        assert _orient2(pl, a, b, c) > 0 if strict else _orient2(pl, a, b, c) >= 0
    _check_chain(t, loops)
    assert sum(_orient2(pl, a, b, c) for a, b, c in t) == sum(_area2(pl, lp) for lp in loops)


def _square(x0: int, y0: int, s: int, cw: bool = False) -> FloatArray:
    sq = np.array([(x0, y0), (x0 + s, y0), (x0 + s, y0 + s), (x0, y0 + s)], dtype=np.float64)
    return sq[::-1].copy() if cw else sq


def test_triangulate_regions_all_modes_in_one_batch() -> None:
    """Empty region, single triangle, ear-clipped loops, regions with holes and a loop
    the clipper gives up on (manifold3d), in any normal direction, in one call."""
    reg = _Regions()
    reg.add([])  # no loops: no triangles
    reg.add([np.array([(0, 0), (4, 0), (0, 3)])], normal=(0, 1, 1))  # its own triangle
    reg.add([_comb([3, 1, 4, 1, 5])], normal=(1, 2, 3))  # ear-clipped
    reg.add([_square(0, 0, 10), _square(3, 3, 4, cw=True)], normal=(0, 0, -1))  # hole
    reg.add([_spiral(1.5, 40)])
    # a zero-length edge: no certified ear for it, manifold3d's triangulator instead
    dup = np.array([(0, 0), (4, 0), (4, 0), (4, 4), (0, 4)], dtype=np.float64)
    reg.add([dup], normal=(-1, 0, 0))
    reg.add([_square(0, 0, 30), _square(2, 2, 5, cw=True), _square(20, 20, 6, cw=True)])
    reg.add([_comb([2, 2])], normal=(0, -1, 0))
    # separate counter-clockwise pieces of one face: each loop ear-clipped
    reg.add([_square(0, 0, 4), _comb([3, 1, 2]) + 20.0, _square(-9, 0, 2)], normal=(1, 1, 0))
    # one of them unclippable: the whole region goes to manifold3d
    reg.add([_square(0, 0, 4), dup + 10.0])
    tri, off = reg.run()
    reg.check(tri, off, degenerate={5, 9})
    # the way each region went (0 none, 1 own triangle, 2 ear-clipped, 3 manifold3d)
    args = reg.arrays()
    mode, pts, _ = _walk_mod._prepare(*args)
    assert mode.tolist() == [0, 1, 2, 3, 2, 2, 3, 2, 2, 2]
    _walk_mod._ears(mode, pts, args[1], args[2], args[0])
    assert mode.tolist() == [0, 1, 2, 3, 2, 3, 3, 2, 2, 3]


def test_triangulate_regions_falls_back_for_long_loops() -> None:
    """A single loop longer than ``EAR_MAX`` goes to manifold3d."""
    m = EAR_MAX + 7
    t = 2.0 * np.pi * np.arange(m) / m
    circle = np.rint(np.column_stack([np.cos(t), np.sin(t)]) * 1e6)
    reg = _Regions()
    reg.add([_square(0, 0, 3)])
    reg.add([circle])
    tri, off = reg.run()
    assert off[-1] - off[1] == m - 2
    # exact area and orientation on the integer circle
    p = _exact(circle)
    loc = tri[off[1] :] - tri[off[1] :].min()
    assert all(_orient2(p, a, b, c) > 0 for a, b, c in loc.tolist())
    assert sum(_orient2(p, a, b, c) for a, b, c in loc.tolist()) == _area2(p, range(m))


@FAST
@given(star_polygons, st.integers(0, 10_000))
def test_triangulate_regions_random_batches(data: tuple[list[int], list[int]], seed: int) -> None:
    rng = np.random.default_rng(seed)
    outer = _star(*data, 720)
    assume(_is_simple(outer) and _area2(_exact(outer), range(len(outer))) > 0)
    reg = _Regions()
    reg.add([outer], normal=rng.normal(size=3).tolist())
    # a square with a random square hole beside it
    s = int(rng.integers(10, 1000))
    h = int(rng.integers(1, s - 2))
    x = int(rng.integers(1, s - h))
    y = int(rng.integers(1, s - h))
    reg.add([_square(0, 0, s), _square(x, y, h, cw=True)], normal=rng.normal(size=3).tolist())
    tri, off = reg.run()
    # the clipper sees the points projected on the plane (rounded): three consecutive
    # collinear vertices can give a triangle of exactly zero area in the exact 2D values
    p = _exact(outer)
    n = len(p)
    flat = any(_orient2(p, (i - 1) % n, i, (i + 1) % n) == 0 for i in range(n))
    reg.check(tri, off, degenerate={0} if flat else None)


# --------------------------------------------------------------------------- loop walk

# the unit square, corners 0..3 counter-clockwise about +z; chain points from key 4 on
SQUARE = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]


def _walk(
    regions: Sequence[dict[str, object]], points: dict[int, tuple[float, float]]
) -> tuple[int, int, list[list[list[int]]]]:
    """Run :func:`walk` on regions given as dicts: ``corners`` (keys), ``edges`` (key
    pairs), ``bnd`` (key -> polygon edge index of chain ends), ``inside``; key positions
    from ``points`` (z = 0). Returns ``(status, bad, loops per region)``."""
    n_keys = max(points) + 1
    kpos = np.zeros((n_keys, 3))
    for k, (x, y) in points.items():
        kpos[k, :2] = (x, y)
    corner_off = [0]
    corner_keys: list[int] = []
    edge_off = [0]
    ef: list[int] = []
    et: list[int] = []
    bf: list[int] = []
    bt: list[int] = []
    inside = []
    for reg in regions:
        corners = list(reg["corners"])  # type: ignore[call-overload]
        corner_keys += corners
        corner_off.append(len(corner_keys))
        bnd: dict[int, int] = reg.get("bnd", {})  # type: ignore[assignment]
        for a, b in reg.get("edges", []):  # type: ignore[attr-defined]
            ef.append(a)
            et.append(b)
            bf.append(bnd.get(a, -1))
            bt.append(bnd.get(b, -1))
        edge_off.append(len(ef))
        inside.append(bool(reg.get("inside", False)))

    def arr(x: list[int]) -> IntArray:
        return np.array(x, dtype=np.int64)

    status, bad, lk, lo, rlo = wk.walk(
        arr(corner_off),
        arr(corner_keys),
        np.ascontiguousarray(kpos[corner_keys]),
        arr(edge_off),
        arr(ef),
        arr(et),
        arr(bf),
        arr(bt),
        np.array(inside, dtype=np.bool_),
        kpos,
    )
    if status != 0:
        return int(status), int(bad), []
    out = []
    for r in range(len(regions)):
        out.append([lk[lo[i] : lo[i + 1]].tolist() for i in range(rlo[r], rlo[r + 1])])
    return 0, -1, out


def _canon(loop: Sequence[int]) -> tuple[int, ...]:
    """A loop rotated to start at its smallest key."""
    i = loop.index(min(loop))
    return tuple(loop[i:]) + tuple(loop[:i])


def _pts(**extra: tuple[float, float]) -> dict[int, tuple[float, float]]:
    pts = dict(enumerate(SQUARE))
    pts.update({int(k[1:]): v for k, v in extra.items()})
    return pts


def _loop_area(points: dict[int, tuple[float, float]], loop: Sequence[int]) -> float:
    return 0.5 * sum(
        points[a][0] * points[b][1] - points[b][0] * points[a][1]
        for a, b in zip(loop, [*loop[1:], loop[0]], strict=True)
    )


SQ = {"corners": [0, 1, 2, 3]}


@pytest.mark.parametrize(
    ("region", "points", "expected", "area"),
    [
        # no chains: the whole boundary, or nothing
        ({**SQ, "inside": True}, _pts(), [(0, 1, 2, 3)], 1.0),
        ({**SQ, "inside": False}, _pts(), [], 0.0),
        # one chain across, bottom (edge 0) to top (edge 2): the region on its left
        (
            {**SQ, "edges": [(4, 5)], "bnd": {4: 0, 5: 2}},
            _pts(k4=(0.5, 0.0), k5=(0.5, 1.0)),
            [(0, 4, 5, 3)],
            0.5,
        ),
        # the same chain through an inner point, its edges listed out of order
        (
            {**SQ, "edges": [(6, 5), (4, 6)], "bnd": {4: 0, 5: 2}},
            _pts(k4=(0.5, 0.0), k5=(0.5, 1.0), k6=(0.25, 0.5)),
            [(0, 4, 6, 5, 3)],
            0.375,
        ),
        # two chains: the two outer strips
        (
            {**SQ, "edges": [(4, 5), (6, 7)], "bnd": {4: 0, 5: 2, 6: 2, 7: 0}},
            _pts(k4=(0.3, 0.0), k5=(0.3, 1.0), k6=(0.7, 1.0), k7=(0.7, 0.0)),
            [(0, 4, 5, 3), (1, 2, 6, 7)],
            0.6,
        ),
        # two chains the other way round: the middle strip, one loop
        (
            {**SQ, "edges": [(5, 4), (7, 6)], "bnd": {4: 0, 5: 2, 6: 2, 7: 0}},
            _pts(k4=(0.3, 0.0), k5=(0.3, 1.0), k6=(0.7, 1.0), k7=(0.7, 0.0)),
            [(4, 7, 6, 5)],
            0.4,
        ),
        # a chain cutting one corner off (from edge 0 to edge 1)
        (
            {**SQ, "edges": [(5, 4)], "bnd": {4: 0, 5: 1}},
            _pts(k4=(0.5, 0.0), k5=(1.0, 0.5)),
            [(1, 5, 4)],
            0.125,
        ),
        # the complement: the chain reversed keeps the other three corners
        (
            {**SQ, "edges": [(4, 5)], "bnd": {4: 0, 5: 1}},
            _pts(k4=(0.5, 0.0), k5=(1.0, 0.5)),
            [(0, 4, 5, 2, 3)],
            0.875,
        ),
        # a closed clockwise chain inside: a hole in the whole square
        (
            {**SQ, "edges": [(4, 7), (7, 6), (6, 5), (5, 4)], "inside": True},
            _pts(k4=(0.25, 0.25), k5=(0.75, 0.25), k6=(0.75, 0.75), k7=(0.25, 0.75)),
            [(0, 1, 2, 3), (4, 7, 6, 5)],
            0.75,
        ),
        # a closed counter-clockwise chain, the boundary outside: an island
        (
            {**SQ, "edges": [(4, 5), (5, 6), (6, 7), (7, 4)], "inside": False},
            _pts(k4=(0.25, 0.25), k5=(0.75, 0.25), k6=(0.75, 0.75), k7=(0.25, 0.75)),
            [(4, 5, 6, 7)],
            0.25,
        ),
    ],
)
def test_walk_configurations(
    region: dict[str, object],
    points: dict[int, tuple[float, float]],
    expected: list[tuple[int, ...]],
    area: float,
) -> None:
    status, _, loops = _walk([region], points)
    assert status == 0
    assert sorted(_canon(lp) for lp in loops[0]) == sorted(_canon(lp) for lp in expected)
    assert sum(_loop_area(points, lp) for lp in loops[0]) == pytest.approx(area)


def test_walk_several_regions_sharing_keys() -> None:
    """Regions are independent (per-key state is reset between them), even when they
    share chain points, as neighbouring split triangles do; a region without chains and
    outside contributes no loop."""
    pts = _pts(k4=(0.5, 0.0), k5=(0.5, 1.0))
    regions: list[dict[str, object]] = [
        {**SQ, "edges": [(4, 5)], "bnd": {4: 0, 5: 2}},
        {**SQ, "inside": False},
        {**SQ, "edges": [(5, 4)], "bnd": {4: 0, 5: 2}},
        {**SQ, "edges": [(4, 5)], "bnd": {4: 0, 5: 2}},
        {**SQ, "inside": True},
    ]
    status, _, loops = _walk(regions, pts)
    assert status == 0
    assert [[_canon(lp) for lp in r] for r in loops] == [
        [(0, 4, 5, 3)],
        [],
        [(1, 2, 5, 4)],
        [(0, 4, 5, 3)],
        [(0, 1, 2, 3)],
    ]


@pytest.mark.parametrize(
    ("region", "points", "code"),
    [
        # two chain edges leave point 4
        (
            {**SQ, "edges": [(4, 5), (4, 6)], "bnd": {4: 0, 5: 2, 6: 2}},
            _pts(k4=(0.5, 0.0), k5=(0.4, 1.0), k6=(0.6, 1.0)),
            1,
        ),
        # two chains merging: more starts than ends
        (
            {**SQ, "edges": [(4, 6), (5, 6), (6, 7)], "bnd": {4: 0, 5: 0, 7: 2}},
            _pts(k4=(0.3, 0.0), k5=(0.7, 0.0), k6=(0.5, 0.5), k7=(0.5, 1.0)),
            2,
        ),
        # a chain ending inside the polygon
        (
            {**SQ, "edges": [(4, 5)], "bnd": {4: 0}},
            _pts(k4=(0.5, 0.0), k5=(0.5, 0.5)),
            3,
        ),
        # a chain ending on a corner
        (
            {**SQ, "edges": [(4, 5)], "bnd": {4: 0, 5: 2}},
            _pts(k4=(0.0, 0.0), k5=(0.5, 1.0)),
            4,
        ),
        # crossing chains: two ends follow each other along the boundary
        (
            {**SQ, "edges": [(4, 5), (6, 7)], "bnd": {4: 0, 5: 2, 6: 0, 7: 2}},
            _pts(k4=(0.2, 0.0), k5=(0.5, 1.0), k6=(0.4, 0.0), k7=(0.3, 1.0)),
            5,
        ),
    ],
)
def test_walk_inconsistent_chains_report_their_error(
    region: dict[str, object], points: dict[int, tuple[float, float]], code: int
) -> None:
    """The walk reports a :data:`WALK_ERRORS` code and the region (the fast path turns it
    into a ``FastCutError`` and falls back)."""
    ok = {**SQ, "edges": [(8, 9)], "bnd": {8: 0, 9: 2}}
    pts = {**points, 8: (0.5, 0.0), 9: (0.5, 1.0)}
    status, bad, _ = _walk([ok, region], pts)
    assert (status, bad) == (code, 1)
    assert code in wk.WALK_ERRORS


def test_walk_loops_triangulate_to_the_region() -> None:
    """The walk's loops fed to :func:`triangulate_regions`: the two outer strips and a
    square with a hole, areas exact."""
    pts = _pts(k4=(0.25, 0.0), k5=(0.25, 1.0), k6=(0.75, 1.0), k7=(0.75, 0.0))
    pts.update({8: (0.375, 0.25), 9: (0.625, 0.25), 10: (0.625, 0.75), 11: (0.375, 0.75)})
    regions: list[dict[str, object]] = [
        {**SQ, "edges": [(4, 5), (6, 7)], "bnd": {4: 0, 5: 2, 6: 2, 7: 0}},
        {**SQ, "edges": [(8, 11), (11, 10), (10, 9), (9, 8)], "inside": True},
    ]
    n_keys = max(pts) + 1
    kpos = np.zeros((n_keys, 3))
    for k, (x, y) in pts.items():
        kpos[k, :2] = (x, y)
    status, _, loops = _walk(regions, pts)
    assert status == 0
    keys = [k for r in loops for lp in r for k in lp]
    loop_off = np.cumsum([0] + [len(lp) for r in loops for lp in r])
    region_loop_off = np.cumsum([0] + [len(r) for r in loops])
    tri, off = triangulate_regions(
        np.array(keys, dtype=np.int64),
        loop_off.astype(np.int64),
        region_loop_off.astype(np.int64),
        kpos,
        np.array([[0.0, 0.0, 1.0]] * 2),
    )
    p = [_exact(kpos[i : i + 1, :2])[0] for i in range(n_keys)]
    for r, want in enumerate([Fraction(1, 2), Fraction(7, 8)]):
        t = tri[off[r] : off[r + 1]].tolist()
        assert all(_orient2(p, a, b, c) > 0 for a, b, c in t)
        _check_chain(t, loops[r])
        assert Fraction(sum(_orient2(p, a, b, c) for a, b, c in t), 2) == want


# --------------------------------------------------------------------------- welding


def _weld_reference(
    vertices: FloatArray, cvo: IntArray, broken: NDArray[np.bool_], first_key: int
) -> tuple[IntArray, IntArray]:
    """Brute force: all pairs of broken-cell rows within the tolerance joined, keys in
    the order of each group's lowest row."""
    rows = [v for c in range(len(broken)) if broken[c] for v in range(cvo[c], cvo[c + 1])]
    vkey = np.full(len(vertices), -1, dtype=np.int64)
    if not rows:
        return vkey, np.zeros(0, dtype=np.int64)
    pts = vertices[rows]
    size = float(np.sqrt(np.sum((pts.max(axis=0) - pts.min(axis=0)) ** 2)))
    tol = 1e-9 * max(size, 1e-300)
    parent = list(range(len(rows)))

    def find(i: int) -> int:
        while parent[i] != i:
            i = parent[i]
        return i

    d2 = np.sum((pts[:, None, :] - pts[None, :, :]) ** 2, axis=2)
    for i, j in zip(*np.nonzero(d2 <= tol * tol), strict=True):
        ri, rj = find(int(i)), find(int(j))
        if ri != rj:
            parent[max(ri, rj)] = min(ri, rj)
    roots = sorted({find(i) for i in range(len(rows))})
    rank = {r: q for q, r in enumerate(roots)}
    for i, v in enumerate(rows):
        vkey[v] = first_key + rank[find(i)]
    return vkey, np.array([rows[r] for r in roots], dtype=np.int64)


def _cells_with_duplicates(
    seed: int, n_cells: int, n_base: int, jitter: float
) -> tuple[FloatArray, IntArray, NDArray[np.bool_]]:
    """Cell vertex rows drawn from a few base points (copies within ``jitter`` of the
    extent), plus unique points; some cells not broken."""
    rng = np.random.default_rng(seed)
    base = rng.random((n_base, 3)) * 10.0 - 5.0
    counts = rng.integers(1, 12, size=n_cells)
    cvo = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    m = int(cvo[-1])
    pick = rng.integers(0, n_base, size=m)
    verts = base[pick] + rng.normal(size=(m, 3)) * jitter * 10.0
    # some rows exact copies, some far-off unique points
    exact = rng.random(m) < 0.3
    verts[exact] = base[pick[exact]]
    uniq = rng.random(m) < 0.1
    verts[uniq] = rng.random((int(uniq.sum()), 3)) * 10.0 - 5.0
    broken = rng.random(n_cells) < 0.7
    return np.ascontiguousarray(verts), cvo, broken


@FAST
@given(
    st.integers(0, 10_000),
    st.integers(1, 30),
    st.integers(1, 40),
    st.sampled_from([0.0, 1e-14, 1e-12, 1e-11, 3e-10, 2e-9]),
)
def test_weld_keys_match_brute_force(seed: int, n_cells: int, n_base: int, jitter: float) -> None:
    verts, cvo, broken = _cells_with_duplicates(seed, n_cells, n_base, jitter)
    vkey, rows = capk.weld_keys(verts, cvo, broken, 17)
    ref_key, ref_rows = _weld_reference(verts, cvo, broken, 17)
    np.testing.assert_array_equal(vkey, ref_key)
    np.testing.assert_array_equal(rows, ref_rows)


@FAST
@given(st.integers(0, 10_000), st.sampled_from([0.0, 1e-13, 1e-12, 3e-10, 2e-9]))
def test_weld_keys_do_not_depend_on_row_order(seed: int, jitter: float) -> None:
    """Permuting the rows (one broken cell) gives the same groups; keys are numbered by
    each group's lowest row (the tie rule), so they follow the permutation's order."""
    verts, _, _ = _cells_with_duplicates(seed, 8, 15, jitter)
    m = len(verts)
    cvo = np.array([0, m], dtype=np.int64)
    broken = np.ones(1, dtype=np.bool_)
    vkey, rows = capk.weld_keys(verts, cvo, broken, 0)
    perm = np.random.default_rng(seed + 1).permutation(m)
    pkey, prow = capk.weld_keys(np.ascontiguousarray(verts[perm]), cvo, broken, 0)
    # same partition: row perm[i] and i are in corresponding groups
    a, b = vkey[perm], pkey
    pairs = set(zip(a.tolist(), b.tolist(), strict=True))
    assert len(pairs) == len(set(a.tolist())) == len(set(b.tolist()))
    # keys in order of first appearance, each new key's row its group's lowest
    first = list(dict.fromkeys(pkey.tolist()))
    assert first == list(range(len(first)))
    np.testing.assert_array_equal(pkey[prow], np.arange(len(prow)))
    assert all(int(prow[k]) == int(np.flatnonzero(pkey == k)[0]) for k in range(len(prow)))
    np.testing.assert_array_equal(vkey[rows], np.arange(len(rows)))


def test_weld_keys_basics() -> None:
    verts = np.array(
        [
            [0.0, 0.0, 0.0],
            [1.0, 1.0, 1.0],
            [1.0 + 1e-12, 1.0, 1.0],  # equal to rounding: welded to row 1
            [1.0 + 1e-6, 1.0, 1.0],  # distinct
            [0.0, 0.0, 0.0],  # in a cell that is not broken
            [1.0, 1.0, 1.0 - 1e-13],
        ]
    )
    cvo = np.array([0, 2, 4, 5, 6], dtype=np.int64)
    broken = np.array([True, True, False, True])
    vkey, rows = capk.weld_keys(verts, cvo, broken, 100)
    assert vkey.tolist() == [100, 101, 101, 102, -1, 101]
    assert rows.tolist() == [0, 1, 3]
    # nothing broken: no keys
    vkey, rows = capk.weld_keys(verts, cvo, np.zeros(4, dtype=np.bool_), 5)
    assert (vkey == -1).all() and len(rows) == 0


def test_weld_keys_groups_are_transitive() -> None:
    """A run of points each within the tolerance of the next is one group."""
    extent = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    run = np.column_stack([0.5 + 0.6e-9 * np.arange(5), np.zeros(5), np.zeros(5)])
    verts = np.ascontiguousarray(np.vstack([extent, run[::-1]]))
    vkey, rows = capk.weld_keys(verts, np.array([0, 7], dtype=np.int64), np.array([True]), 0)
    assert vkey.tolist() == [0, 1, 2, 2, 2, 2, 2]
    assert rows.tolist() == [0, 1, 2]


def test_face_boxes_are_the_faces_vertex_bounds() -> None:
    rng = np.random.default_rng(3)
    n_cells = 6
    counts = rng.integers(4, 9, size=n_cells)
    cvo = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    verts = rng.normal(size=(int(cvo[-1]), 3))
    faces: list[list[int]] = []
    cfo = [0]
    for c in range(n_cells):
        for _ in range(int(rng.integers(3, 7))):
            faces.append(rng.choice(int(counts[c]), size=3, replace=False).tolist())
        cfo.append(len(faces))
    fvo = np.concatenate([[0], np.cumsum([len(f) for f in faces])]).astype(np.int64)
    fverts = np.array([v for f in faces for v in f], dtype=np.int64)
    lo, hi = capk.face_boxes(verts, np.array(cfo, dtype=np.int64), fvo, fverts, cvo)
    for c in range(n_cells):
        for f in range(cfo[c], cfo[c + 1]):
            pts = verts[cvo[c] + np.array(faces[f])]
            np.testing.assert_array_equal(lo[f], pts.min(axis=0))
            np.testing.assert_array_equal(hi[f], pts.max(axis=0))


# --------------------------------------------------------------------------- key table


def _key5(row: IntArray) -> tuple[int, int, int, int, int]:
    a, b, c, d, e = (int(x) for x in row)
    return a, b, c, d, e


def _insert_all(keys_in: Sequence[tuple[int, int, int, int, int]], size: int) -> list[int]:
    """Key IDs of ``keys_in`` through :func:`_slot` (new keys numbered in order of first
    appearance), rehashing as the cut kernel does when the table is half full."""
    table = np.full(size, -1, dtype=np.int64)
    keys = np.zeros((len(keys_in) + 1, 5), dtype=np.int64)
    nk = 0
    ids = []
    for key in keys_in:
        slot = int(ck._slot(table, keys, key))
        kid = int(table[slot])
        if kid < 0:
            if 2 * (nk + 1) > table.shape[0]:
                table = ck._rehash(table, keys, 0, nk)
                slot = int(ck._slot(table, keys, key))
                assert table[slot] < 0
            kid = nk
            nk += 1
            keys[kid] = key
            table[slot] = kid
        ids.append(kid)
    # every key is found again after all the growth
    for key, kid in zip(keys_in, ids, strict=True):
        assert table[ck._slot(table, keys, key)] == kid
    return ids


key_lists = st.lists(
    st.tuples(
        st.integers(0, 2),
        st.integers(0, 50),
        st.integers(0, 50),
        st.integers(0, 1 << 40),
        st.integers(0, 3),
    ),
    min_size=1,
    max_size=300,
)


@FAST
@given(key_lists)
def test_key_table_gives_one_id_per_key(keys_in: list[tuple[int, ...]]) -> None:
    typed = [(a, b, c, d, e) for a, b, c, d, e in keys_in]
    # repeats of earlier keys, shuffled in
    typed += [typed[i] for i in range(0, len(typed), 3)]
    ids = _insert_all(typed, 4)
    first: dict[tuple[int, int, int, int, int], int] = {}
    for key, kid in zip(typed, ids, strict=True):
        assert first.setdefault(key, kid) == kid  # same key, same ID
    assert len(set(first.values())) == len(first)  # distinct keys, distinct IDs
    assert sorted(first.values()) == list(range(len(first)))
    # deterministic: the same sequence (and any starting table size) gives the same IDs
    assert _insert_all(typed, 4) == ids
    assert _insert_all(typed, 1024) == ids


def test_key_table_rehash_keeps_every_key() -> None:
    rng = np.random.default_rng(0)
    raw = rng.integers(0, 1 << 30, size=(500, 5))
    raw[:, 0] = rng.integers(1, 3, size=500)
    keys = np.ascontiguousarray(raw.astype(np.int64))
    table = np.full(2048, -1, dtype=np.int64)
    first = 20  # key IDs below ``first`` (mesh vertices) are never in the table
    for kid in range(first, len(keys)):
        key = _key5(keys[kid])
        table[ck._slot(table, keys, key)] = kid
    big = ck._rehash(table, keys, first, len(keys))
    assert big.shape == (4096,)
    assert sorted(big[big >= 0].tolist()) == list(range(first, len(keys)))
    for kid in range(first, len(keys)):
        key = _key5(keys[kid])
        assert big[ck._slot(big, keys, key)] == kid
    absent = (9, 9, 9, 9, 9)
    assert big[ck._slot(big, keys, absent)] == -1
