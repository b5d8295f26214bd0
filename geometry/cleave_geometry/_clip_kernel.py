"""Numba kernel: convex polytopes clipped by half-spaces.

A polytope lives in a *buffer* ``(V, FS, FV, FP)``:

* ``V`` ``(MV, 3)`` float64 — vertex positions (the first ``nv`` rows are used);
* ``FS`` ``(MF + 1,)`` int64 — face ``f``'s vertices are ``FV[FS[f]:FS[f + 1]]``;
* ``FV`` ``(MFV,)`` int64 — face vertex indices, counter-clockwise seen from outside;
* ``FP`` ``(MF, 4)`` float64 — face ``f``'s plane ``(n, d)``: ``n · x <= d`` inside.

with its counts ``(nv, nf)``. :func:`clip` writes ``P ∩ {n · x <= d}`` into a second
buffer; :func:`clip_all` clips by many planes, alternating between two buffers. Work
arrays are bundled in :func:`work_buffers`. :func:`clip_face_records` is the clip for
any per-face record in place of ``FP`` (a row of any width and type; the Voronoi
kernel keeps each face's label there). A plane that cannot be applied cleanly (a
buffer overflow, or a cap that does not close because of near-coplanar vertices) is
skipped: the result is then larger than the exact intersection, never smaller, so a
covering polytope stays covering.

This module is private; :mod:`cleave_geometry.clip` is the public entry point.
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np

#: A plane ``(nx, ny, nz, d)``: ``n · x <= d`` is inside.
Plane = tuple[float, float, float, float]
#: Two indices or counts: an edge ``(a, b)``; ``(vertices, edge points)`` made.
Pair = tuple[int, int]
#: What a clip returns: ``(status, nv, nf)``.
Outcome = tuple[int, int, int]

#: :func:`clip` outcomes.
CHANGED = 0
UNCHANGED = 1
EMPTY = 2
OVERFLOW = 3
TOPOLOGY = 4


@nb.njit(cache=True, nogil=True)
def poly_buffers(max_vertices: int = 512, max_faces: int = 256) -> tuple[Any, ...]:
    """An empty polytope buffer ``(V, FS, FV, FP)`` of the given capacity."""
    return (
        np.empty((max_vertices, 3)),
        np.zeros(max_faces + 1, dtype=np.int64),
        np.empty(8 * max_faces + 8 * max_vertices, dtype=np.int64),
        np.empty((max_faces, 4)),
    )


@nb.njit(cache=True, nogil=True)
def work_buffers(max_vertices: int = 512) -> tuple[Any, ...]:
    """Work arrays of :func:`clip`: per-vertex side and new index, the edge-point table
    and the cap segments."""
    return (
        np.empty(max_vertices),
        np.empty(max_vertices, dtype=np.int64),
        np.empty((max_vertices, 3), dtype=np.int64),
        np.empty((max_vertices, 2), dtype=np.int64),
    )


@nb.njit(cache=True, nogil=True)
def box_into(P: Any, lo: np.ndarray, hi: np.ndarray) -> tuple[int, int]:
    """The axis-aligned box ``[lo, hi]`` into buffer ``P``; returns ``(nv, nf)``."""
    V, FS, FV, FP = P
    for i in range(8):
        V[i, 0] = hi[0] if i & 1 else lo[0]
        V[i, 1] = hi[1] if i & 2 else lo[1]
        V[i, 2] = hi[2] if i & 4 else lo[2]
    # faces: -x, +x, -y, +y, -z, +z (outward, counter-clockwise)
    quads = ((0, 4, 6, 2), (1, 3, 7, 5), (0, 1, 5, 4), (2, 6, 7, 3), (0, 2, 3, 1), (4, 5, 7, 6))
    FS[0] = 0
    for f in range(6):
        q = quads[f]
        for k in range(4):
            FV[4 * f + k] = q[k]
        FS[f + 1] = 4 * f + 4
        axis = f // 2
        for c in range(3):
            FP[f, c] = 0.0
        if f % 2:
            FP[f, axis] = 1.0
            FP[f, 3] = hi[axis]
        else:
            FP[f, axis] = -1.0
            FP[f, 3] = -lo[axis]
    return 8, 6


@nb.njit(cache=True, nogil=True)
def plane_of(row: np.ndarray) -> Plane:
    """Plane row ``(n, d)`` as the tuple ``(nx, ny, nz, d)`` the clip takes."""
    return row[0], row[1], row[2], row[3]


@nb.njit(cache=True, nogil=True)
def outside(V: np.ndarray, i: int, plane: Plane) -> float:
    """How far vertex ``i`` lies outside ``plane`` ``(nx, ny, nz, d)`` (negative: inside)."""
    nx, ny, nz, d = plane
    return float(V[i, 0] * nx + V[i, 1] * ny + V[i, 2] * nz - d)


@nb.njit(cache=True, nogil=True)
def cuts(V: np.ndarray, nv: int, plane: Plane, eps: float) -> bool:
    """Whether some vertex lies more than ``eps`` outside ``plane``."""
    for i in range(nv):  # noqa: SIM110 (numba: a plain loop, no generator)
        if outside(V, i, plane) > eps:
            return True
    return False


@nb.njit(cache=True, nogil=True)
def _sides(V: np.ndarray, nv: int, plane: Plane, eps: float, side: np.ndarray) -> tuple[int, int]:
    """Signed distances of the vertices to ``plane``; ``(outside, strictly inside)``."""
    n_out = 0
    n_in = 0
    for i in range(nv):
        s = outside(V, i, plane)
        side[i] = s
        if s > eps:
            n_out += 1
        elif s < -eps:
            n_in += 1
    return n_out, n_in


@nb.njit(cache=True, nogil=True)
def _keep(V: np.ndarray, nv: int, side: np.ndarray, eps: float, V2: np.ndarray, idx: Any) -> int:
    """Copy the vertices on the inner side into ``V2``; ``idx[i]``: their new index."""
    nv2 = 0
    for i in range(nv):
        if side[i] <= eps:
            V2[nv2, 0] = V[i, 0]
            V2[nv2, 1] = V[i, 1]
            V2[nv2, 2] = V[i, 2]
            idx[i] = nv2
            nv2 += 1
        else:
            idx[i] = -1
    return nv2


@nb.njit(cache=True, nogil=True)
def _start_clip(
    V: np.ndarray,
    nv: int,
    nf: int,
    V2: np.ndarray,
    side: np.ndarray,
    idx: np.ndarray,
    plane: Plane,
    eps: float,
) -> Outcome:
    """The vertices' sides of ``plane`` and the inner ones copied into ``V2``:
    ``(CHANGED, nv2, 0)`` to go on with the faces, else the outcome of :func:`clip`."""
    if nv > side.shape[0]:
        return OVERFLOW, 0, 0
    n_out, n_in = _sides(V, nv, plane, eps, side)
    if n_out == 0:
        return UNCHANGED, nv, nf
    if n_in == 0:
        return EMPTY, 0, 0
    return CHANGED, _keep(V, nv, side, eps, V2, idx), 0


@nb.njit(cache=True, nogil=True)
def _known_point(edges: np.ndarray, made: int, edge: Pair) -> int:
    """The point already made on ``edge`` (among the first ``made`` rows of the
    edge-point table: both faces of an edge share it), or -1."""
    a, b = edge
    for e in range(made):
        if edges[e, 0] == a and edges[e, 1] == b:
            return int(edges[e, 2])
    return -1


@nb.njit(cache=True, nogil=True)
def _edge_point(
    V: np.ndarray, V2: np.ndarray, edges: np.ndarray, t: float, edge: Pair, counts: Pair
) -> tuple[int, Pair]:
    """The point at ``t`` along ``edge`` ``(a inside, b outside)``, where it meets the
    plane, into ``V2`` and the edge-point table. ``counts``: ``(nv2, edge points)``;
    returns ``(index, counts)``, index -1 when a buffer is full. Its arguments are few
    enough for LLVM to inline it into the face walk (with the side array as well it
    did not, and the calls cost a fifth of the Voronoi kernel)."""
    a, b = edge
    nv2, ne = counts
    if nv2 >= V2.shape[0] or ne >= edges.shape[0]:
        return -1, counts
    for c in range(3):
        V2[nv2, c] = V[a, c] + t * (V[b, c] - V[a, c])
    edges[ne, 0] = a
    edges[ne, 1] = b
    edges[ne, 2] = nv2
    return nv2, (nv2 + 1, ne + 1)


@nb.njit(cache=True, nogil=True)
def _close_cap(
    FS2: np.ndarray,
    FV2: np.ndarray,
    FP2: np.ndarray,
    nf2: int,
    wp: int,
    cap: Any,
    seg: np.ndarray,
    nseg: int,
) -> int:
    """Chain the cap segments (enter → exit of every cut face) into the new face, with
    record ``cap``, at face-vertex cursor ``wp``; returns the new face count, or -1 when
    they do not form one loop."""
    if nseg < 3:
        return nf2
    if nf2 >= FP2.shape[0] or wp + nseg > FV2.shape[0]:
        return -1
    cur = seg[0, 0]
    for _ in range(nseg):
        FV2[wp] = cur
        wp += 1
        nxt = -1
        for s in range(nseg):
            if seg[s, 0] == cur:
                nxt = seg[s, 1]
                break
        if nxt < 0:
            return -1
        cur = nxt
    if cur != seg[0, 0]:
        return -1
    FS2[nf2 + 1] = wp
    for c in range(FP2.shape[1]):
        FP2[nf2, c] = cap[c]
    return nf2 + 1


@nb.njit(cache=True, nogil=True)
def clip_face_records(
    P: Any, nv: int, nf: int, Q: Any, W: Any, plane: Plane, cap: Any, eps: float
) -> Outcome:
    """:func:`clip` by ``plane`` ``(nx, ny, nz, d)`` for buffers of any face record:
    every piece of a face keeps the face's record, the new face gets ``cap``.

    The faces are walked here, not in a helper per face: such a call, with the arrays'
    reference counts, costs as much as the walk."""
    V, FS, FV, FP = P
    V2, FS2, FV2, FP2 = Q
    side, idx, edges, seg = W
    status, nv2, nf2 = _start_clip(V, nv, nf, V2, side, idx, plane, eps)
    if status != CHANGED:
        return status, nv2, nf2
    limit = FV2.shape[0] - 2
    counts = (nv2, 0)
    nseg = wp = 0
    FS2[0] = 0
    for f in range(nf):
        begin = wp
        enter = leave = -1
        start, stop = FS[f], FS[f + 1]
        for k in range(start, stop):
            cur = FV[k]
            nxt = FV[k + 1] if k + 1 < stop else FV[start]
            cin = side[cur] <= eps
            nin = side[nxt] <= eps
            if wp >= limit:
                return OVERFLOW, 0, 0
            if cin:
                FV2[wp] = idx[cur]
                wp += 1
            if cin == nin:
                continue
            # The boundary crosses the plane on this edge: at its inner end when that
            # lies on the plane, else at a new point on the edge.
            edge = (cur, nxt) if cin else (nxt, cur)
            v = int(idx[edge[0]])
            if side[edge[0]] < -eps:
                v = _known_point(edges, counts[1], edge)
                if v < 0:
                    t = side[edge[0]] / (side[edge[0]] - side[edge[1]])
                    v, counts = _edge_point(V, V2, edges, t, edge, counts)
                FV2[wp] = v
                wp += 1
            if v < 0:
                return OVERFLOW, 0, 0
            if cin:
                leave = v
            else:
                enter = v
        if wp - begin < 3:
            wp = begin
        elif nf2 >= FP2.shape[0]:
            return OVERFLOW, 0, 0
        else:
            FS2[nf2 + 1] = wp
            for c in range(FP2.shape[1]):
                FP2[nf2, c] = FP[f, c]
            nf2 += 1
        if enter >= 0 and leave >= 0 and enter != leave:
            if nseg >= seg.shape[0]:
                return OVERFLOW, 0, 0
            seg[nseg, 0] = enter
            seg[nseg, 1] = leave
            nseg += 1
    nf2 = _close_cap(FS2, FV2, FP2, nf2, wp, cap, seg, nseg)
    if nf2 < 0:
        return TOPOLOGY, 0, 0
    return CHANGED, counts[0], nf2


@nb.njit(cache=True, nogil=True)
def clip(P: Any, nv: int, nf: int, Q: Any, W: Any, plane: np.ndarray, eps: float) -> Outcome:
    """``P ∩ {plane[:3] · x <= plane[3]}`` into ``Q``: ``(status, nv2, nf2)``.

    ``UNCHANGED``: no vertex is more than ``eps`` outside (``Q`` not written);
    ``EMPTY``: none is more than ``eps`` inside; ``OVERFLOW``/``TOPOLOGY``: the clip
    could not be made (``Q`` is garbage, ``P`` untouched). Each face keeps its inner
    vertices and gains the points where its boundary crosses the plane (shared by the
    two faces of the edge); those crossings, chained, are the new face."""
    return clip_face_records(P, nv, nf, Q, W, plane_of(plane), plane, eps)


@nb.njit(cache=True, nogil=True)
def copy_into(P: Any, nv: int, nf: int, Q: Any) -> None:
    """Copy the polytope in ``P`` into ``Q``."""
    Q[0][:nv] = P[0][:nv]
    Q[1][: nf + 1] = P[1][: nf + 1]
    Q[2][: P[1][nf]] = P[2][: P[1][nf]]
    Q[3][:nf] = P[3][:nf]


@nb.njit(cache=True, nogil=True)
def clip_all(P: Any, nv: int, nf: int, Q: Any, W: Any, planes: np.ndarray, eps: float) -> Outcome:
    """``P`` clipped by every plane row of ``planes``, the result back in ``P`` (``Q``
    is scratch): ``(status, nv, nf)`` with status ``EMPTY`` or ``CHANGED``/``UNCHANGED``.
    Planes that cannot be applied cleanly are skipped (the result only grows)."""
    changed = False
    in_p = True
    for k in range(planes.shape[0]):
        src, dst = (P, Q) if in_p else (Q, P)
        status, nv2, nf2 = clip_face_records(
            src, nv, nf, dst, W, plane_of(planes[k]), planes[k], eps
        )
        if status == EMPTY:
            return EMPTY, 0, 0
        if status == CHANGED:
            in_p = not in_p
            nv, nf = nv2, nf2
            changed = True
    if not in_p:
        copy_into(Q, nv, nf, P)
    return (CHANGED if changed else UNCHANGED), nv, nf


@nb.njit(cache=True, nogil=True)
def volume(P: Any, nv: int, nf: int) -> float:
    """The enclosed volume (face fans about the first vertex)."""
    V, FS, FV = P[0], P[1], P[2]
    if nv == 0:
        return 0.0
    ox, oy, oz = V[0, 0], V[0, 1], V[0, 2]
    total = 0.0
    for f in range(nf):
        a = FV[FS[f]]
        for k in range(FS[f] + 1, FS[f + 1] - 1):
            b, c = FV[k], FV[k + 1]
            ax, ay, az = V[a, 0] - ox, V[a, 1] - oy, V[a, 2] - oz
            bx, by, bz = V[b, 0] - ox, V[b, 1] - oy, V[b, 2] - oz
            cx, cy, cz = V[c, 0] - ox, V[c, 1] - oy, V[c, 2] - oz
            total += ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx)
    return total / 6.0


@nb.njit(cache=True, nogil=True)
def used_vertices(P: Any, nv: int, nf: int) -> np.ndarray:
    """For every vertex its index among the vertices some face uses (-1: unused)."""
    FS, FV = P[1], P[2]
    new = np.full(nv, -1, dtype=np.int64)
    for k in range(FS[nf]):
        new[FV[k]] = 0
    count = 0
    for i in range(nv):
        if new[i] == 0:
            new[i] = count
            count += 1
    return new


@nb.njit(cache=True, nogil=True)
def _used_vertex_rows(P: Any, nv: int, nf: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`used_vertices` and those vertices' positions, in their new order."""
    V = P[0]
    new = used_vertices(P, nv, nf)
    count = 0
    for i in range(nv):
        if new[i] >= 0:
            count += 1
    verts = np.empty((count, 3))
    for i in range(nv):
        if new[i] >= 0:
            verts[new[i]] = V[i]
    return new, verts


@nb.njit(cache=True, nogil=True)
def triangulate(P: Any, nv: int, nf: int) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices, triangles)`` of the polytope: the used vertices and every face as a
    fan (faces are convex), outward."""
    FS, FV = P[1], P[2]
    new, verts = _used_vertex_rows(P, nv, nf)
    nt = 0
    for f in range(nf):
        nt += FS[f + 1] - FS[f] - 2
    tris = np.empty((nt, 3), dtype=np.int32)
    t = 0
    for f in range(nf):
        a = new[FV[FS[f]]]
        for k in range(FS[f] + 1, FS[f + 1] - 1):
            tris[t, 0] = a
            tris[t, 1] = new[FV[k]]
            tris[t, 2] = new[FV[k + 1]]
            t += 1
    return verts, tris


@nb.njit(cache=True, nogil=True)
def compact(P: Any, nv: int, nf: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The polytope as arrays ``(vertices, face_starts, face_vertices, planes)``, only the
    vertices some face uses, renumbered."""
    FS, FV, FP = P[1], P[2], P[3]
    new, verts = _used_vertex_rows(P, nv, nf)
    total = FS[nf]
    fv = np.empty(total, dtype=np.int64)
    for k in range(total):
        fv[k] = new[FV[k]]
    return verts, FS[: nf + 1].copy(), fv, FP[:nf].copy()
