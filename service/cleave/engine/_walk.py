"""Loops of a planar region inside a convex polygon, from its interior boundary chains
and the polygon's own boundary, then triangulated (manifold3d's triangulator).

Used for the caps (a cell face ∩ the mesh volume) and for the remainder's part of a
split triangle. Chains are directed edges with the region on their left; where a chain
ends on the polygon's boundary, the loop continues counter-clockwise along the boundary
to the next chain start.
"""

from __future__ import annotations

import manifold3d as m3
import numba as nb
import numpy as np
from numpy.typing import NDArray

from cleave.engine.uv import plane_basis

FloatArray = NDArray[np.float64]


class WalkError(Exception):
    """The chains are inconsistent (a degenerate configuration): use the fallback."""


def region_loops(
    corner_keys: list[int],
    corner_pos: FloatArray,
    chain_from: list[int],
    chain_to: list[int],
    boundary_edge: dict[int, int],
    kpos: FloatArray,
    boundary_inside: bool,
) -> list[list[int]]:
    """The boundary loops (key lists, CCW about ``normal``; holes clockwise) of the region.

    ``corner_keys``/``corner_pos``: the convex polygon, CCW about ``normal``;
    ``boundary_edge[key]``: for chain endpoints on the boundary, the polygon edge they
    lie on; ``boundary_inside``: with no chain endpoint on the boundary, whether the
    whole polygon boundary belongs to the region.
    """
    succ: dict[int, int] = {}
    has_in: set[int] = set()
    for a, b in zip(chain_from, chain_to, strict=True):
        if a in succ:
            raise WalkError("two chain edges leave one point")
        succ[a] = b
        has_in.add(b)
    starts = [k for k in succ if k not in has_in]
    ends = [k for k in has_in if k not in succ]
    if len(starts) != len(ends):
        raise WalkError("unbalanced chain ends")
    m = len(corner_keys)
    link: dict[int, list[int]] = {}
    if starts:
        events: list[tuple[int, float, int, int]] = []
        cp = np.asarray(corner_pos, dtype=np.float64).tolist()
        for kind, pts in ((1, starts), (2, ends)):
            for k in pts:
                i = boundary_edge.get(k)
                if i is None:
                    raise WalkError("a chain ends off the polygon boundary")
                a0, a1, a2 = cp[i]
                b0, b1, b2 = cp[(i + 1) % m]
                d0, d1, d2 = b0 - a0, b1 - a1, b2 - a2
                den = d0 * d0 + d1 * d1 + d2 * d2
                x0, x1, x2 = kpos[k].tolist()
                dot = (x0 - a0) * d0 + (x1 - a1) * d1 + (x2 - a2) * d2
                t = dot / den if den > 0 else 0.0
                if not 0.0 < t < 1.0:
                    raise WalkError("a chain ends on a polygon corner")
                events.append((i, t, kind, k))
        for i in range(m):
            events.append((i, 0.0, 0, corner_keys[i]))
        events.sort()
        n_ev = len(events)
        for j, (_, _, kind, k) in enumerate(events):
            if kind != 2:
                continue
            path: list[int] = []
            q = (j + 1) % n_ev
            while True:
                _, _, kq, key = events[q]
                if kq == 0:
                    path.append(key)
                elif kq == 1:
                    path.append(key)
                    break
                else:
                    raise WalkError("two chain ends follow each other on the boundary")
                q = (q + 1) % n_ev
            link[k] = path
    loops: list[list[int]] = []
    seen: set[int] = set()
    for k0 in list(succ):
        if k0 in seen:
            continue
        loop: list[int] = []
        k = k0
        guard = 0
        while k not in seen:
            seen.add(k)
            loop.append(k)
            if k in succ:
                k = succ[k]
            else:
                path = link[k]
                loop.extend(path[:-1])
                k = path[-1]
            guard += 1
            if guard > 1_000_000:
                raise WalkError("runaway loop")
        if k != k0:
            raise WalkError("a loop does not close")
        loops.append(loop)
    if not starts and boundary_inside:
        loops.append(list(corner_keys))
    return loops


def triangulate(loops: list[list[int]], kpos: FloatArray, normal: FloatArray) -> NDArray[np.int64]:
    """Triangles (key triples) of the region bounded by ``loops`` (outer CCW, holes CW
    about ``normal``)."""
    nn = np.asarray(normal, dtype=np.float64)
    u, v = plane_basis((nn / np.sqrt(nn @ nn))[None, :])
    u, v = u[0], v[0]
    flat = np.asarray([k for loop in loops for k in loop], dtype=np.int64)
    if len(loops) == 1 and len(flat) == 3:
        return flat.reshape(1, 3)
    polys = []
    for loop in loops:
        pts = kpos[np.asarray(loop, dtype=np.int64)]
        polys.append(np.column_stack([pts @ u, pts @ v]))
    tri = np.asarray(m3.triangulate(polys), dtype=np.int64).reshape(-1, 3)
    return flat[tri]


def _basis(normal: FloatArray) -> FloatArray:
    """(3, 2) columns u, v: the tangent basis of :func:`plane_basis` for one normal."""
    n0, n1, n2 = (float(x) for x in normal)
    ln = (n0 * n0 + n1 * n1 + n2 * n2) ** 0.5
    n0, n1, n2 = n0 / ln, n1 / ln, n2 / ln
    a = [abs(n0), abs(n1), abs(n2)]
    k = a.index(min(a))
    ax = [0.0, 0.0, 0.0]
    ax[k] = 1.0
    u0 = n1 * ax[2] - n2 * ax[1]
    u1 = n2 * ax[0] - n0 * ax[2]
    u2 = n0 * ax[1] - n1 * ax[0]
    lu = (u0 * u0 + u1 * u1 + u2 * u2) ** 0.5
    u0, u1, u2 = u0 / lu, u1 / lu, u2 / lu
    v0 = n1 * u2 - n2 * u1
    v1 = n2 * u0 - n0 * u2
    v2 = n0 * u1 - n1 * u0
    return np.array([[u0, v0], [u1, v1], [u2, v2]])


@nb.njit(cache=True)
def _project(
    kpos: np.ndarray, keys: np.ndarray, rstart: np.ndarray, bases: np.ndarray
) -> np.ndarray:
    """Every region's points in its plane's (u, v) basis, the regions moved apart along x
    (each by twice the previous one's size)."""
    out = np.empty((keys.shape[0], 2))
    cursor = 0.0
    for r in range(rstart.shape[0] - 1):
        lo0, lo1, hi0, hi1 = np.inf, np.inf, -np.inf, -np.inf
        for i in range(rstart[r], rstart[r + 1]):
            q = keys[i]
            x = (
                kpos[q, 0] * bases[r, 0, 0]
                + kpos[q, 1] * bases[r, 1, 0]
                + kpos[q, 2] * bases[r, 2, 0]
            )
            y = (
                kpos[q, 0] * bases[r, 0, 1]
                + kpos[q, 1] * bases[r, 1, 1]
                + kpos[q, 2] * bases[r, 2, 1]
            )
            out[i, 0] = x
            out[i, 1] = y
            lo0 = min(lo0, x)
            lo1 = min(lo1, y)
            hi0 = max(hi0, x)
            hi1 = max(hi1, y)
        size = max(hi0 - lo0, hi1 - lo1)
        sx = cursor - lo0
        sy = 0.0 - lo1
        for i in range(rstart[r], rstart[r + 1]):
            out[i, 0] += sx
            out[i, 1] += sy
        cursor += 2.0 * size + 1e-9
    return out


class BatchTriangulator:
    """Triangulates many planar regions with one call of manifold3d's triangulator: each
    region's loops are projected on its plane and moved apart along x."""

    def __init__(self) -> None:
        self.keys: list[int] = []
        self.loop_lens: list[int] = []
        self.loop_owner: list[int] = []
        self.region_lens: list[int] = []
        self.bases: list[FloatArray] = []
        self.direct: dict[int, NDArray[np.int64]] = {}
        self.count = 0
        self.kpos: FloatArray = np.zeros((0, 3))

    def add(self, loops: list[list[int]], kpos: FloatArray, normal: FloatArray) -> int:
        """Queue one region (its keys index ``kpos``, which may only grow between calls);
        returns its ticket."""
        ticket = self.count
        self.count += 1
        if not loops:
            self.direct[ticket] = np.zeros((0, 3), dtype=np.int64)
            return ticket
        if len(loops) == 1 and len(loops[0]) == 3:
            self.direct[ticket] = np.asarray(loops, dtype=np.int64).reshape(1, 3)
            return ticket
        self.kpos = kpos
        self.bases.append(_basis(normal))
        total = 0
        for loop in loops:
            self.keys.extend(loop)
            self.loop_lens.append(len(loop))
            self.loop_owner.append(ticket)
            total += len(loop)
        self.region_lens.append(total)
        return ticket

    def run(self) -> list[NDArray[np.int64]]:
        """The triangles (key triples) of every queued region, by ticket."""
        out = [self.direct.get(i, np.zeros((0, 3), dtype=np.int64)) for i in range(self.count)]
        if not self.bases:
            return out
        keys = np.asarray(self.keys, dtype=np.int64)
        rstart = np.zeros(len(self.region_lens) + 1, dtype=np.int64)
        np.cumsum(self.region_lens, out=rstart[1:])
        pts = _project(np.ascontiguousarray(self.kpos), keys, rstart, np.asarray(self.bases))
        lens = np.asarray(self.loop_lens, dtype=np.int64)
        polys = np.split(pts, np.cumsum(lens)[:-1])
        tri = np.asarray(m3.triangulate(polys), dtype=np.int64).reshape(-1, 3)
        owner = np.repeat(np.asarray(self.loop_owner, dtype=np.int64), lens)
        t_owner = owner[tri[:, 0]]
        if np.any(owner[tri[:, 1]] != t_owner) or np.any(owner[tri[:, 2]] != t_owner):
            raise WalkError("a triangle spans two regions")
        order = np.argsort(t_owner, kind="stable")
        tk = keys[tri[order]]
        bounds = np.searchsorted(t_owner[order], np.arange(self.count + 1))
        for i in range(self.count):
            if i not in self.direct:
                out[i] = tk[bounds[i] : bounds[i + 1]]
        return out
