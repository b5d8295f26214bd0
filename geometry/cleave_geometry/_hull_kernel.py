"""Numba kernel: the convex hull of a 3-D point set (quickhull).

Faces are triangles with outward planes and, per edge ``k`` (from corner ``k`` to
``k + 1``), the face across it. Each face owns the points outside it (a linked list);
the farthest is added next: the faces it sees are removed and the horizon is joined to
it. Points within ``eps`` of a face count as on it, so the hull may miss points by at
most ``eps``. :func:`convex_hull` returns ``(status, vertices, triangles)``; status is
not ``OK`` for fewer than four points spanning a volume (``FLAT``) or when the buffers
or the topology give out (``FAILED``: use another hull).

This module is private; :mod:`cleave_geometry.hull` is the public entry point.
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np

OK = 0
FLAT = 1
FAILED = 2

#: A range of faces ``(first, stop)``.
Span = tuple[int, int]
#: A triangle's corners ``(a, b, c)``.
Corners = tuple[int, int, int]


@nb.njit(cache=True, nogil=True)
def _plane(p: np.ndarray, a: int, b: int, c: int, out: np.ndarray, f: int) -> bool:
    """The plane through ``a, b, c`` (counter-clockwise = outward) into ``out[f]``."""
    ux, uy, uz = p[b, 0] - p[a, 0], p[b, 1] - p[a, 1], p[b, 2] - p[a, 2]
    vx, vy, vz = p[c, 0] - p[a, 0], p[c, 1] - p[a, 1], p[c, 2] - p[a, 2]
    nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    length = (nx * nx + ny * ny + nz * nz) ** 0.5
    if length == 0.0:
        return False
    out[f, 0], out[f, 1], out[f, 2] = nx / length, ny / length, nz / length
    out[f, 3] = out[f, 0] * p[a, 0] + out[f, 1] * p[a, 1] + out[f, 2] * p[a, 2]
    return True


@nb.njit(cache=True, nogil=True)
def _dist(p: np.ndarray, i: int, pl: np.ndarray, f: int) -> float:
    return float(p[i, 0] * pl[f, 0] + p[i, 1] * pl[f, 1] + p[i, 2] * pl[f, 2] - pl[f, 3])


@nb.njit(cache=True, nogil=True)
def _simplex(p: np.ndarray, eps: float) -> tuple[int, int, int, int]:
    """Four points spanning a volume (the extremes of the widest axis, the point farthest
    from their line, the one farthest from their plane); -1s when the set is flat."""
    n = p.shape[0]
    best = -1.0
    i0 = i1 = 0
    for axis in range(3):
        lo = hi = 0
        for i in range(n):
            if p[i, axis] < p[lo, axis]:
                lo = i
            if p[i, axis] > p[hi, axis]:
                hi = i
        d = p[hi, axis] - p[lo, axis]
        if d > best:
            best, i0, i1 = d, lo, hi
    if best <= eps:
        return -1, -1, -1, -1
    ux, uy, uz = p[i1, 0] - p[i0, 0], p[i1, 1] - p[i0, 1], p[i1, 2] - p[i0, 2]
    i2 = -1
    best = eps * eps * (ux * ux + uy * uy + uz * uz)
    for i in range(n):
        wx, wy, wz = p[i, 0] - p[i0, 0], p[i, 1] - p[i0, 1], p[i, 2] - p[i0, 2]
        cx, cy, cz = uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx
        d = cx * cx + cy * cy + cz * cz
        if d > best:
            best, i2 = d, i
    if i2 < 0:
        return -1, -1, -1, -1
    pl = np.empty((1, 4))
    if not _plane(p, i0, i1, i2, pl, 0):
        return -1, -1, -1, -1
    i3 = -1
    best = eps
    for i in range(n):
        d = abs(_dist(p, i, pl, 0))
        if d > best:
            best, i3 = d, i
    if i3 < 0:
        return -1, -1, -1, -1
    if _dist(p, i3, pl, 0) > 0:  # the fourth point must lie below the first face
        i1, i2 = i2, i1
    return i0, i1, i2, i3


@nb.njit(cache=True, nogil=True)
def _hull_buffers(n: int) -> Any:
    """The hull's state for ``n`` points: per face its corners, the faces across its
    edges, its plane, whether it is alive and its outside list (first point, farthest
    point and distance); per point the next on its list."""
    cap = 8 * n + 64
    return (
        np.empty((cap, 3), dtype=np.int64),
        np.full((cap, 3), -1, dtype=np.int64),
        np.empty((cap, 4)),
        np.zeros(cap, dtype=np.bool_),
        np.full(cap, -1, dtype=np.int64),
        np.full(cap, -1, dtype=np.int64),
        np.zeros(cap),
        np.full(n, -1, dtype=np.int64),
    )


@nb.njit(cache=True, nogil=True)
def _scratch(n: int, cap: int) -> Any:
    """Work arrays of one step: visible faces (flags, stack, list), the horizon edges
    ``(a, b, face beyond)``, per point the new face whose horizon edge starts there, and
    the points to (re)assign."""
    return (
        np.zeros(cap, dtype=np.bool_),
        np.empty(cap, dtype=np.int64),
        np.empty(cap, dtype=np.int64),
        np.empty((cap, 3), dtype=np.int64),
        np.full(n, -1, dtype=np.int64),
        np.empty(n, dtype=np.int64),
    )


@nb.njit(cache=True, nogil=True)
def _assign(
    p: np.ndarray, H: Any, points: np.ndarray, count: int, candidates: Span, eps: float
) -> None:
    """Put each of ``points[:count]``, in order, on the outside list of the first live
    face of ``candidates`` ``(first, stop)`` it lies more than ``eps`` above (none: it is
    inside)."""
    _, _, pl, alive, head, far, fard, nxt = H
    first, stop = candidates
    for q in range(count):
        i = points[q]
        for f in range(first, stop):
            if not alive[f]:
                continue
            d = _dist(p, i, pl, f)
            if d > eps:
                nxt[i] = head[f]
                head[f] = i
                if d > fard[f]:
                    fard[f], far[f] = d, i
                break


@nb.njit(cache=True, nogil=True)
def _new_face(p: np.ndarray, corners: Corners, H: Any, nf: int) -> int:
    """Add face ``corners`` ``(a, b, c)`` as face ``nf``; its index (-1: degenerate or
    out of room)."""
    faces, _, pl, alive, head, far, fard, _ = H
    a, b, c = corners
    if nf >= faces.shape[0] or not _plane(p, a, b, c, pl, nf):
        return -1
    faces[nf, 0], faces[nf, 1], faces[nf, 2] = a, b, c
    alive[nf] = True
    head[nf] = -1
    far[nf] = -1
    fard[nf] = 0.0
    return nf


@nb.njit(cache=True, nogil=True)
def _edge_slot(faces: np.ndarray, f: int, a: int, b: int) -> int:
    """The edge ``k`` of face ``f`` that runs from ``a`` to ``b`` (-1: none)."""
    for k in range(3):
        if faces[f, k] == a and faces[f, (k + 1) % 3] == b:
            return k
    return -1


@nb.njit(cache=True, nogil=True)
def _start_hull(p: np.ndarray, simplex: Any, H: Any, S: Any, eps: float) -> bool:
    """The tetrahedron ``simplex`` (``(i0, i1, i2)`` has ``i3`` below it) as faces 0-3,
    neighbours linked, every other point on an outside list; False if degenerate."""
    faces, nbr = H[0], H[1]
    i0, i1, i2, i3 = simplex
    tet = ((i0, i1, i2), (i0, i3, i1), (i1, i3, i2), (i2, i3, i0))
    for f in range(4):
        if _new_face(p, tet[f], H, f) < 0:
            return False
    for f in range(4):
        for k in range(3):
            a, b = faces[f, k], faces[f, (k + 1) % 3]
            for g in range(4):
                if g != f and _edge_slot(faces, g, b, a) >= 0:
                    nbr[f, k] = g
    points = S[5]
    count = 0
    for i in range(p.shape[0]):
        if i != i0 and i != i1 and i != i2 and i != i3:
            points[count] = i
            count += 1
    _assign(p, H, points, count, (0, 4), eps)
    return True


@nb.njit(cache=True, nogil=True)
def convex_hull(p: np.ndarray, eps: float) -> tuple[int, np.ndarray, np.ndarray]:
    """``(status, vertex_indices, triangles)`` of the hull of ``p`` (triangles index
    ``p`` directly, outward)."""
    n = p.shape[0]
    empty_v = np.zeros(0, dtype=np.int64)
    empty_t = np.zeros((0, 3), dtype=np.int64)
    if n < 4:
        return FLAT, empty_v, empty_t
    simplex = _simplex(p, eps)
    if simplex[0] < 0:
        return FLAT, empty_v, empty_t
    H = _hull_buffers(n)
    S = _scratch(n, H[0].shape[0])
    if not _start_hull(p, simplex, H, S, eps):
        return FAILED, empty_v, empty_t
    status, nf = _grow_hull(p, H, S, eps)
    if status != OK:
        return status, empty_v, empty_t
    return _collect(H[0], H[3], nf, n)


@nb.njit(cache=True, nogil=True)
def _grow_hull(p: np.ndarray, H: Any, S: Any, eps: float) -> tuple[int, int]:
    """Add outside points until no face has any: ``(status, face count)``."""
    alive, head, far = H[3], H[4], H[5]
    nf = 4
    f = 0
    while f < nf:
        if not alive[f] or head[f] < 0:
            f += 1
            continue
        apex = far[f]
        nvis, nhz = _horizon(p, apex, f, H, S, eps)
        if nvis < 0:
            return FAILED, nf
        first = nf
        nf = _join_horizon(p, apex, H, S, nhz, first)
        if nf < 0:
            return FAILED, first
        count = _take_outside(H, S, nvis, apex)
        _assign(p, H, S[5], count, (first, nf), eps)
    return OK, nf


@nb.njit(cache=True, nogil=True)
def _join_horizon(p: np.ndarray, apex: int, H: Any, S: Any, nhz: int, nf: int) -> int:
    """Join the ``nhz`` horizon edges to ``apex`` (a new face each, from ``nf`` on) and
    link the new faces to their neighbours: the new face count, or -1 when a face
    cannot be made or the neighbourhood is broken."""
    faces, nbr = H[0], H[1]
    hz, start_of = S[3], S[4]
    first = nf
    for e in range(nhz):
        a, b, beyond = hz[e, 0], hz[e, 1], hz[e, 2]
        g = _new_face(p, (a, b, apex), H, nf)
        if g < 0:
            return -1
        nf += 1
        nbr[g, 0] = beyond
        k = _edge_slot(faces, beyond, b, a)
        if k < 0:
            return -1
        nbr[beyond, k] = g
        start_of[a] = g
    for g in range(first, nf):
        nbr[g, 1] = start_of[faces[g, 1]]  # the new face whose horizon edge starts at b
        nbr[g, 2] = -1
    for g in range(first, nf):
        h = nbr[g, 1]  # face (b, c, apex): its edge apex -> b is g's b -> apex reversed
        if h < 0 or faces[h, 0] != faces[g, 1]:
            return -1
        nbr[h, 2] = g
    for e in range(nhz):
        start_of[hz[e, 0]] = -1
    return nf


@nb.njit(cache=True, nogil=True)
def _take_outside(H: Any, S: Any, nvis: int, apex: int) -> int:
    """The outside points of the ``nvis`` faces ``apex`` saw, but ``apex``, into the
    scratch point list (in list order; returns how many); those faces' lists emptied and
    their marks cleared."""
    head, nxt = H[4], H[7]
    visible, vis_list, points = S[0], S[2], S[5]
    count = 0
    for q in range(nvis):
        v = vis_list[q]
        i = head[v]
        while i >= 0:
            if i != apex:
                points[count] = i
                count += 1
            i = nxt[i]
        head[v] = -1
        visible[v] = False
    return count


@nb.njit(cache=True, nogil=True)
def _horizon(p: np.ndarray, apex: int, f: int, H: Any, S: Any, eps: float) -> tuple[int, int]:
    """Mark (and kill) the faces ``apex`` sees, starting from ``f``, and list the
    horizon edges (``a → b`` of a visible face whose neighbour beyond is not visible):
    ``(visible count, horizon count)``; ``(-1, -1)`` when the neighbourhood is broken."""
    faces, nbr, pl, alive = H[0], H[1], H[2], H[3]
    visible, stack, vis_list, hz = S[0], S[1], S[2], S[3]
    nvis = 0
    top = 0
    stack[top] = f
    top += 1
    visible[f] = True
    while top > 0:
        top -= 1
        g = stack[top]
        vis_list[nvis] = g
        nvis += 1
        for k in range(3):
            h = nbr[g, k]
            if h < 0:
                return -1, -1
            if not visible[h] and _dist(p, apex, pl, h) > eps:
                visible[h] = True
                stack[top] = h
                top += 1
    nhz = 0
    for q in range(nvis):
        g = vis_list[q]
        for k in range(3):
            h = nbr[g, k]
            if not visible[h]:
                hz[nhz, 0], hz[nhz, 1], hz[nhz, 2] = faces[g, k], faces[g, (k + 1) % 3], h
                nhz += 1
        alive[g] = False
    return nvis, nhz


@nb.njit(cache=True, nogil=True)
def _collect(faces: np.ndarray, alive: np.ndarray, nf: int, n: int) -> tuple[int, Any, Any]:
    """The live faces and the points they use."""
    used = np.zeros(n, dtype=np.bool_)
    count = 0
    for f in range(nf):
        if alive[f]:
            count += 1
            for k in range(3):
                used[faces[f, k]] = True
    tris = np.empty((count, 3), dtype=np.int64)
    t = 0
    for f in range(nf):
        if alive[f]:
            tris[t] = faces[f]
            t += 1
    n_used = 0
    for i in range(n):
        if used[i]:
            n_used += 1
    verts = np.empty(n_used, dtype=np.int64)
    k = 0
    for i in range(n):
        if used[i]:
            verts[k] = i
            k += 1
    return OK, verts, tris
