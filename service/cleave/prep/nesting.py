"""Nesting of closed shells: which shell lies inside which, decided by ray parity.

A *shell* is a closed, consistently wound surface (a sheet of a closed mesh). Shells that
do not cross are nested or apart; a shell inside an odd number of others bounds a cavity
(it must face inward), inside an even number it bounds solid (it must face outward).
Shell S lies inside shell T when every sample point of S (triangle centroids) is inside
T by ray parity and no triangle of S pierces T (the :mod:`cleave.prep.intersect` screen);
otherwise a pair whose boxes overlap is *unresolved*: the parts may cross, and only a
boolean union can tell.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cleave.prep import topology as topo
from cleave.prep.intersect import crossing_pairs

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
#: A shell: vertex positions and the triangles (indices into them) that form it.
Shell = tuple[FloatArray, NDArray[np.integer]]

#: Sample points (triangle centroids) per shell in a containment test.
SAMPLES = 16
#: Point-triangle candidate pairs per vectorised chunk of a parity test.
_CHUNK = 1 << 21
#: Most (cell, triangle) entries of the (y, z) grid (see :func:`_yz_grid`).
_MAX_ENTRIES = 1 << 24


@dataclass(frozen=True)
class Nesting:
    """Per shell: ``depth`` (how many shells contain it), ``parent`` (the innermost one,
    ``-1`` for none); and the number of ``unresolved`` pairs (overlapping boxes, not
    proven nested: they may cross)."""

    depth: IntArray
    parent: IntArray
    unresolved: int

    @property
    def outward(self) -> NDArray[np.bool_]:
        """Which shells must face outward (even depth); the others bound cavities."""
        return np.asarray(self.depth % 2 == 0, dtype=np.bool_)


def flat(count: int) -> Nesting:
    """The nesting of ``count`` shells treated as side by side (every one outward)."""
    return Nesting(np.zeros(count, np.int64), np.full(count, -1, np.int64), 0)


def nesting(shells: Sequence[Shell]) -> Nesting | None:
    """How the closed ``shells`` nest; ``None`` when too many of their boxes overlap to
    test (more than :func:`~cleave.prep.topology.box_overlap_pairs`' limit)."""
    n = len(shells)
    if n < 2:
        return flat(n)
    boxes = np.array([_box(p, t) for p, t in shells])
    pairs = topo.box_overlap_pairs(boxes[:, 0], boxes[:, 1])
    if pairs is None:
        return None
    sizes = np.array([abs(topo.signed_volume(p, t)) for p, t in shells])
    outer, inner = _candidates(boxes, sizes, pairs)
    unresolved = len(pairs) - len(outer)
    crossing = _crossing_shells(shells, outer, inner)
    inside = np.zeros(len(outer), bool)
    for o in np.unique(outer).tolist():
        rows = np.flatnonzero(outer == o)
        pts = [sample_points(*shells[int(i)]) for i in inner[rows].tolist()]
        hit = inside_closed(shells[o][0], shells[o][1], np.concatenate(pts))
        ends = np.cumsum([len(p) for p in pts])
        inside[rows] = [bool(h.all()) for h in np.split(hit, ends[:-1])]
    keep = inside & ~crossing
    unresolved += int(np.count_nonzero(~keep))
    outer, inner = outer[keep], inner[keep]
    depth = np.bincount(inner, minlength=n).astype(np.int64)
    parent = np.full(n, -1, np.int64)
    for i in np.argsort(-sizes[outer], kind="stable").tolist():  # smallest container last
        parent[inner[i]] = outer[i]
    return Nesting(depth, parent, unresolved)


def _box(positions: FloatArray, triangles: NDArray[np.integer]) -> FloatArray:
    p = positions[np.asarray(triangles).reshape(-1)]
    return np.stack([p.min(axis=0), p.max(axis=0)])


def _candidates(boxes: FloatArray, sizes: FloatArray, pairs: IntArray) -> tuple[IntArray, IntArray]:
    """Of the box-overlapping ``pairs``, those where one box contains the other: (outer,
    inner) shells, the outer one the larger by volume."""
    i, j = pairs[:, 0], pairs[:, 1]
    i_holds_j = np.all((boxes[i, 0] <= boxes[j, 0]) & (boxes[j, 1] <= boxes[i, 1]), axis=1)
    j_holds_i = np.all((boxes[j, 0] <= boxes[i, 0]) & (boxes[i, 1] <= boxes[j, 1]), axis=1)
    i_outer = i_holds_j & (~j_holds_i | (sizes[i] >= sizes[j]))
    j_outer = j_holds_i & ~i_outer
    outer = np.concatenate([i[i_outer], j[j_outer]])
    inner = np.concatenate([j[i_outer], i[j_outer]])
    order = np.lexsort((inner, outer))
    return outer[order].astype(np.int64), inner[order].astype(np.int64)


def _crossing_shells(shells: Sequence[Shell], outer: IntArray, inner: IntArray) -> NDArray[Any]:
    """For each candidate pair, whether a triangle of one shell pierces the other (all
    ``True`` when the screen has too many candidates to run)."""
    if len(outer) == 0:
        return np.zeros(0, bool)
    involved = np.unique(np.concatenate([outer, inner]))
    pos, tri, label = [], [], []
    base = 0
    for k in involved.tolist():
        p, t = shells[k]
        used, local = np.unique(np.asarray(t, np.int64), return_inverse=True)
        pos.append(p[used])
        tri.append(local.reshape(-1, 3) + base)
        label.append(np.full(len(t), k, np.int64))
        base += len(used)
    labels = np.concatenate(label)
    hits = crossing_pairs(np.concatenate(pos), np.concatenate(tri))
    if hits is None:
        return np.ones(len(outer), bool)
    a, b = labels[hits[:, 0]], labels[hits[:, 1]]
    width = len(shells)
    crossed = np.unique(np.concatenate([a * width + b, b * width + a]))
    return np.isin(outer * width + inner, crossed)


def sample_points(positions: FloatArray, triangles: NDArray[np.integer]) -> FloatArray:
    """Up to :data:`SAMPLES` points on the shell: centroids of evenly spaced triangles."""
    t = np.asarray(triangles, np.int64)
    rows = np.unique(np.linspace(0, len(t) - 1, min(SAMPLES, len(t))).round().astype(np.int64))
    return np.asarray(positions[t[rows]].mean(axis=1), np.float64)


def inside_closed(
    positions: FloatArray, triangles: NDArray[np.integer], points: FloatArray
) -> NDArray[np.bool_]:
    """Whether each point (n, 3) lies inside the closed surface, by the parity of the
    triangles a +x ray from it crosses, over all of the surface's shells (so a point in
    a cavity is outside). Triangles are found through a (y, z) grid; a ray through an
    edge or vertex is counted once, by a symbolic perturbation of the point computed on
    each edge in one fixed direction (so both triangles of an edge agree)."""
    p = np.asarray(positions, np.float64)
    t = np.asarray(triangles, np.int64)
    q = np.asarray(points, np.float64).reshape(-1, 3)
    starts, items, origin, cell, dims = _yz_grid(p, t)
    g = np.floor((q[:, 1:] - origin) / cell).astype(np.int64)
    ok = np.all((g >= 0) & (g < dims), axis=1)
    b = np.where(ok, g[:, 0] * dims[1] + g[:, 1], 0)
    counts = np.where(ok, starts[b + 1] - starts[b], 0)
    crossings = np.zeros(len(q), np.int64)
    ends = np.cumsum(counts)
    first = 0
    while first < len(q):
        last = int(np.searchsorted(ends, (ends[first - 1] if first else 0) + _CHUNK, "right"))
        last = max(last, first + 1)
        sel = np.arange(first, last)
        c = counts[sel]
        point = np.repeat(sel, c)
        offset = np.arange(int(c.sum())) - np.repeat(np.cumsum(c) - c, c)
        tri = items[np.repeat(starts[b[sel]], c) + offset]
        hit = _ray_hits(p, t[tri], q[point])
        crossings += np.bincount(point[hit], minlength=len(q))
        first = last
    return np.asarray(crossings % 2 == 1, dtype=np.bool_)


def _ray_hits(p: FloatArray, tri: IntArray, q: FloatArray) -> NDArray[np.bool_]:
    """Whether the +x ray from each point ``q[k]`` crosses triangle ``tri[k]``."""
    signs = []
    for k in range(3):
        a, b = tri[:, k], tri[:, (k + 1) % 3]
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        o = _orient(p[lo], p[hi], q)
        signs.append(np.where(a < b, o, -o))
    s0, s1, s2 = signs
    within = ((s0 > 0) & (s1 > 0) & (s2 > 0)) | ((s0 < 0) & (s1 < 0) & (s2 < 0))
    a0 = p[tri[:, 0]]
    n = np.cross(p[tri[:, 1]] - a0, p[tri[:, 2]] - a0)
    nx = np.where(n[:, 0] != 0, n[:, 0], 1.0)
    x = a0[:, 0] - (n[:, 1] * (q[:, 1] - a0[:, 1]) + n[:, 2] * (q[:, 2] - a0[:, 2])) / nx
    return np.asarray(within & (n[:, 0] != 0) & (x > q[:, 0]), dtype=np.bool_)


def _orient(a: FloatArray, b: FloatArray, q: FloatArray) -> FloatArray:
    """Side of ``q`` against the edge ``a -> b`` in the (y, z) plane; on the line, the
    side of ``q`` moved by ``(+e, +e^2)`` (never zero unless the edge is a point)."""
    o = (b[:, 1] - a[:, 1]) * (q[:, 2] - a[:, 2]) - (b[:, 2] - a[:, 2]) * (q[:, 1] - a[:, 1])
    tie = np.where(b[:, 2] != a[:, 2], a[:, 2] - b[:, 2], b[:, 1] - a[:, 1])
    return np.asarray(np.where(o != 0, o, tie), np.float64)


def _yz_grid(
    p: FloatArray, t: IntArray
) -> tuple[IntArray, IntArray, FloatArray, FloatArray, IntArray]:
    """CSR grid of the triangles' (y, z) boxes: starts, items, origin, cell, dims."""
    c = p[t][:, :, 1:]
    tlo, thi = c.min(axis=1), c.max(axis=1)
    lo, hi = tlo.min(axis=0), thi.max(axis=0)
    ext = np.maximum(hi - lo, 1e-12 * max(float(np.max(hi - lo)), 1e-300))
    g = int(max(1, min(1024, np.sqrt(len(t) / 2.0))))
    while True:
        dims = np.array([g, g], dtype=np.int64)
        cell = ext / dims
        a = np.clip(np.floor((tlo - lo) / cell), 0, dims - 1).astype(np.int64)
        b = np.clip(np.floor((thi - lo) / cell), 0, dims - 1).astype(np.int64)
        span = b - a + 1
        counts = span[:, 0] * span[:, 1]
        # Counted before they are made: many triangles spanning the (y, z) box (stacked
        # sheets) coarsen the grid instead of exhausting memory.
        if int(counts.sum()) <= max(_MAX_ENTRIES, len(t)) or g == 1:
            break
        g = max(1, g // 2)
    tri = np.repeat(np.arange(len(t), dtype=np.int64), counts)
    local = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    flat_cell = (a[tri, 0] + local // span[tri, 1]) * g + a[tri, 1] + local % span[tri, 1]
    order = np.argsort(flat_cell, kind="stable")
    starts = np.searchsorted(flat_cell[order], np.arange(g * g + 1)).astype(np.int64)
    return starts, tri[order], lo, cell, dims


def solid_parts(manifold: Any) -> list[Any]:
    """The connected solids of a manifold3d ``Manifold``: its ``decompose()`` parts (one
    per shell, a cavity as a part of negative volume) with every cavity composed back
    into the innermost part around it. A cavity with no part around it is dropped."""
    from cleave.prep.union import to_manifold

    parts = list(manifold.decompose())
    volumes = np.array([float(p.volume()) for p in parts])
    if not np.any(volumes < 0):
        return parts
    shells = [_arrays(p) for p in parts]
    home = containers(shells, volumes)
    out = []
    for k in np.flatnonzero(volumes >= 0).tolist():
        group = [shells[k], *(shells[j] for j in np.flatnonzero(home == k).tolist())]
        if len(group) == 1:
            out.append(parts[k])
            continue
        offsets = np.cumsum([0] + [len(p) for p, _ in group])
        pos = np.concatenate([p for p, _ in group])
        tri = np.concatenate([np.asarray(t) + o for (_, t), o in zip(group, offsets, strict=False)])
        out.append(to_manifold(pos, tri))  # manifold3d's compose() would drop the cavities
    return out


def containers(shells: Sequence[Shell], volumes: FloatArray) -> IntArray:
    """For each shell of negative volume (a cavity of a solid cut into parts that do not
    cross), the innermost shell of positive volume around it (``-1``: none); ``-1`` for
    the others. A sample point of the cavity decides (the shells do not cross)."""
    boxes = np.array([_box(p, t) for p, t in shells])
    home = np.full(len(shells), -1, np.int64)
    solid = np.flatnonzero(volumes > 0)
    for j in np.flatnonzero(volumes < 0).tolist():
        lo, hi = boxes[j]
        around = solid[np.all((boxes[solid, 0] <= lo) & (hi <= boxes[solid, 1]), axis=1)]
        point = sample_points(*shells[j])[:1]
        for k in around[np.argsort(volumes[around], kind="stable")].tolist():
            if inside_closed(shells[k][0], shells[k][1], point)[0]:
                home[j] = k
                break
    return home


def cavities(manifold: Any) -> tuple[int, Any]:
    """How many cavities a manifold3d ``Manifold`` has, and the space they enclose as one
    ``Manifold`` (each cavity shell turned outward; ``None`` when there is none)."""
    import manifold3d

    from cleave.prep.union import to_manifold

    holes = []
    for part in manifold.decompose():
        if float(part.volume()) < 0:
            pos, tri = _arrays(part)
            holes.append(to_manifold(pos, tri[:, ::-1]))
    if not holes:
        return 0, None
    return len(holes), manifold3d.Manifold.batch_boolean(holes, manifold3d.OpType.Add)


def _arrays(manifold: Any) -> Shell:
    """The positions and triangles of a manifold3d ``Manifold``."""
    mesh = manifold.to_mesh64()
    pos = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3]
    return pos, np.asarray(mesh.tri_verts, dtype=np.int64)
