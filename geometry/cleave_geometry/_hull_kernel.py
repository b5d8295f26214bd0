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
def _assign(
    p: np.ndarray,
    i: int,
    faces: np.ndarray,
    nf0: int,
    nf1: int,
    pl: np.ndarray,
    alive: np.ndarray,
    head: np.ndarray,
    nxt: np.ndarray,
    far: np.ndarray,
    fard: np.ndarray,
    eps: float,
) -> None:
    """Put point ``i`` on the outside list of the first live face ``nf0..nf1`` it lies
    more than ``eps`` above (nowhere: it is inside)."""
    for f in range(nf0, nf1):
        if not alive[f]:
            continue
        d = _dist(p, i, pl, f)
        if d > eps:
            nxt[i] = head[f]
            head[f] = i
            if d > fard[f]:
                fard[f], far[f] = d, i
            return


@nb.njit(cache=True, nogil=True)
def _new_face(
    p: np.ndarray,
    a: int,
    b: int,
    c: int,
    faces: np.ndarray,
    pl: np.ndarray,
    alive: np.ndarray,
    head: np.ndarray,
    far: np.ndarray,
    fard: np.ndarray,
    nf: int,
) -> int:
    """Add face ``a, b, c``; its index (-1: degenerate or out of room)."""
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
def convex_hull(p: np.ndarray, eps: float) -> tuple[int, np.ndarray, np.ndarray]:
    """``(status, vertex_indices, triangles)`` of the hull of ``p`` (triangles index
    ``p`` directly, outward)."""
    n = p.shape[0]
    empty_v = np.zeros(0, dtype=np.int64)
    empty_t = np.zeros((0, 3), dtype=np.int64)
    if n < 4:
        return FLAT, empty_v, empty_t
    i0, i1, i2, i3 = _simplex(p, eps)
    if i0 < 0:
        return FLAT, empty_v, empty_t
    cap = 8 * n + 64
    faces = np.empty((cap, 3), dtype=np.int64)
    nb_ = np.full((cap, 3), -1, dtype=np.int64)
    pl = np.empty((cap, 4))
    alive = np.zeros(cap, dtype=np.bool_)
    head = np.full(cap, -1, dtype=np.int64)
    far = np.full(cap, -1, dtype=np.int64)
    fard = np.zeros(cap)
    nxt = np.full(n, -1, dtype=np.int64)
    # the simplex: (i0, i1, i2) has i3 below it
    tet = ((i0, i1, i2), (i0, i3, i1), (i1, i3, i2), (i2, i3, i0))
    nf = 0
    for t in tet:
        if _new_face(p, t[0], t[1], t[2], faces, pl, alive, head, far, fard, nf) < 0:
            return FAILED, empty_v, empty_t
        nf += 1
    for f in range(4):
        for k in range(3):
            a, b = faces[f, k], faces[f, (k + 1) % 3]
            for g in range(4):
                if g != f and _edge_slot(faces, g, b, a) >= 0:
                    nb_[f, k] = g
    for i in range(n):
        if i != i0 and i != i1 and i != i2 and i != i3:
            _assign(p, i, faces, 0, 4, pl, alive, head, nxt, far, fard, eps)
    status, nf = _grow_hull(p, faces, nb_, pl, alive, head, nxt, far, fard, nf, eps)
    if status != OK:
        return status, empty_v, empty_t
    return _collect(faces, alive, nf, n)


@nb.njit(cache=True, nogil=True)
def _grow_hull(
    p: np.ndarray,
    faces: np.ndarray,
    nb_: np.ndarray,
    pl: np.ndarray,
    alive: np.ndarray,
    head: np.ndarray,
    nxt: np.ndarray,
    far: np.ndarray,
    fard: np.ndarray,
    nf: int,
    eps: float,
) -> tuple[int, int]:
    """Add outside points until no face has any: ``(status, face count)``."""
    cap = faces.shape[0]
    visible = np.zeros(cap, dtype=np.bool_)
    stack = np.empty(cap, dtype=np.int64)
    vis_list = np.empty(cap, dtype=np.int64)
    hz = np.empty((cap, 3), dtype=np.int64)  # horizon edges: a, b, face beyond
    start_of = np.full(p.shape[0], -1, dtype=np.int64)
    f = 0
    while f < nf:
        if not alive[f] or head[f] < 0:
            f += 1
            continue
        apex = far[f]
        nvis, nhz = _horizon(p, apex, f, faces, nb_, pl, alive, visible, stack, vis_list, hz, eps)
        if nvis < 0:
            return FAILED, nf
        first = nf
        for e in range(nhz):
            a, b, beyond = hz[e, 0], hz[e, 1], hz[e, 2]
            g = _new_face(p, a, b, apex, faces, pl, alive, head, far, fard, nf)
            if g < 0:
                return FAILED, nf
            nf += 1
            nb_[g, 0] = beyond
            k = _edge_slot(faces, beyond, b, a)
            if k < 0:
                return FAILED, nf
            nb_[beyond, k] = g
            start_of[a] = g
        for g in range(first, nf):
            nb_[g, 1] = start_of[faces[g, 1]]  # the new face whose horizon edge starts at b
            nb_[g, 2] = -1
        for g in range(first, nf):
            h = nb_[g, 1]  # face (b, c, apex): its edge apex -> b is g's b -> apex reversed
            if h < 0 or faces[h, 0] != faces[g, 1]:
                return FAILED, nf
            nb_[h, 2] = g
        for e in range(nhz):
            start_of[hz[e, 0]] = -1
        for q in range(nvis):
            v = vis_list[q]
            i = head[v]
            while i >= 0:
                following = nxt[i]
                if i != apex:
                    _assign(p, i, faces, first, nf, pl, alive, head, nxt, far, fard, eps)
                i = following
            head[v] = -1
            visible[v] = False
    return OK, nf


@nb.njit(cache=True, nogil=True)
def _horizon(
    p: np.ndarray,
    apex: int,
    f: int,
    faces: np.ndarray,
    nb_: np.ndarray,
    pl: np.ndarray,
    alive: np.ndarray,
    visible: np.ndarray,
    stack: np.ndarray,
    vis_list: np.ndarray,
    hz: np.ndarray,
    eps: float,
) -> tuple[int, int]:
    """Mark (and kill) the faces ``apex`` sees, starting from ``f``, and list the
    horizon edges (``a → b`` of a visible face whose neighbour beyond is not visible):
    ``(visible count, horizon count)``; ``(-1, -1)`` when the neighbourhood is broken."""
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
            h = nb_[g, k]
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
            h = nb_[g, k]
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
