"""Numba kernel: bounded 3-D Voronoi cells by successive half-space clipping.

Each cell starts as the region polytope and is clipped by the bisector planes of
its neighbours, nearest first, until no remaining site can reach it (the
"security radius" test used by voro++). The clip is :mod:`cleave_geometry._clip_kernel`'s,
on polytope buffers whose face record is a label: the neighbour site index (>= 0) or
``-1 - k`` for region plane ``k``. Faces are cyclic vertex lists with outward
(counter-clockwise seen from outside) winding.

This module is private; :mod:`cleave_geometry.voronoi` is the public entry point.
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np

from cleave_geometry import _clip_kernel as clipk
from cleave_geometry.buffers import grow

MAX_V = 4096
MAX_F = 2048
MAX_FV = 16384
MAX_CUT = 1024

# Status codes returned per cell: made, made from a neighbour list that ran out, or the
# clip's reason it could not be made.
OK = 0
INCOMPLETE = 1
ERR_EMPTY = clipk.EMPTY
ERR_OVERFLOW = clipk.OVERFLOW
ERR_TOPOLOGY = clipk.TOPOLOGY

#: A point ``(x, y, z)``.
Point = tuple[float, float, float]
#: How much of the output is written: ``(vertices, faces, face vertices)``.
Counts = tuple[int, int, int]


@nb.njit(cache=True, nogil=True)
def _labelled_polytope() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """An empty polytope buffer of the cell capacity whose face record is the label."""
    return (
        np.empty((MAX_V, 3)),
        np.empty(MAX_F + 1, dtype=np.int64),
        # The clip keeps two entries spare (a face may gain two in one step).
        np.empty(MAX_FV + 2, dtype=np.int64),
        np.empty((MAX_F, 1), dtype=np.int64),
    )


@nb.njit(cache=True, nogil=True)
def _cell_buffers() -> tuple[Any, Any, Any, np.ndarray]:
    """Two labelled polytope buffers, the clip's work arrays and the cap's label."""
    work = (
        np.empty(MAX_V),
        np.empty(MAX_V, dtype=np.int64),
        np.empty((MAX_CUT, 3), dtype=np.int64),
        np.empty((MAX_CUT, 2), dtype=np.int64),
    )
    return _labelled_polytope(), _labelled_polytope(), work, np.empty(1, dtype=np.int64)


@nb.njit(cache=True, nogil=True)
def _farthest_sq(V: np.ndarray, nv: int, site: Point) -> float:
    """The largest squared distance from ``site`` to a vertex."""
    px, py, pz = site
    rmax2 = 0.0
    for q in range(nv):
        dx = V[q, 0] - px
        dy = V[q, 1] - py
        dz = V[q, 2] - pz
        r2 = dx * dx + dy * dy + dz * dz
        if r2 > rmax2:
            rmax2 = r2
    return rmax2


@nb.njit(cache=True, nogil=True)
def _bisector(site: Point, q: Point, dd: float) -> clipk.Plane:
    """The plane halfway from ``site`` to ``site + q`` (``dd = |q|²``), facing ``q``."""
    px, py, pz = site
    qx, qy, qz = q
    norm = np.sqrt(dd)
    nx = qx / norm
    ny = qy / norm
    nz = qz / norm
    d = nx * (px + 0.5 * qx) + ny * (py + 0.5 * qy) + nz * (pz + 0.5 * qz)
    return nx, ny, nz, d


@nb.njit(cache=True, nogil=True)
def _clip_cell(
    sites: np.ndarray, i: int, nbrs: np.ndarray, region: Any, buffers: Any, eps: float
) -> tuple[int, Any, int, int, float, bool]:
    """Cell ``i``: the region clipped by the bisectors of ``nbrs`` in order, until the
    next cannot reach it. Returns ``(status, buffer, nv, nf, squared radius, reached)``;
    ``reached``: a neighbour too far to cut was reached (the cell is closed)."""
    P, Q, W, label = buffers
    nv, nf = region[0].shape[0], region[1].shape[0] - 1
    clipk.copy_into(region, nv, nf, P)
    site = (sites[i, 0], sites[i, 1], sites[i, 2])
    px, py, pz = site
    rmax2 = _farthest_sq(P[0], nv, site)
    for j in nbrs:
        qx = sites[j, 0] - px
        qy = sites[j, 1] - py
        qz = sites[j, 2] - pz
        dd = qx * qx + qy * qy + qz * qz
        if dd >= 4.0 * rmax2 * (1.0 + 1e-9) + 4.0 * eps:
            return OK, P, nv, nf, rmax2, True
        plane = _bisector(site, (qx, qy, qz), dd)
        # Most candidate planes miss the cell: test cheaply before clipping.
        if not clipk.cuts(P[0], nv, plane, eps):
            continue
        label[0] = j
        status, nv2, nf2 = clipk.clip_face_records(P, nv, nf, Q, W, plane, label, eps)
        if status == clipk.CHANGED:
            P, Q = Q, P
            nv, nf = nv2, nf2
            rmax2 = _farthest_sq(P[0], nv, site)
        elif status != clipk.UNCHANGED:
            return status, P, nv, nf, rmax2, False
    return OK, P, nv, nf, rmax2, False


@nb.njit(cache=True, nogil=True)
def _output_buffers(nc: int) -> tuple[Any, ...]:
    """Growable ``(vertices, face offsets, face vertices, labels, areas, Newell
    normals)`` for ``nc`` cells."""
    face_offsets = np.empty(nc * 20 + 64, dtype=np.int64)
    face_offsets[0] = 0
    return (
        np.empty((nc * 32 + 64, 3), dtype=np.float64),
        face_offsets,
        np.empty(nc * 110 + 256, dtype=np.int32),
        np.empty(nc * 20 + 64, dtype=np.int32),
        np.empty(nc * 20 + 64, dtype=np.float64),
        np.empty((nc * 20 + 64, 3), dtype=np.float64),
    )


@nb.njit(cache=True, nogil=True)
def _number_used(P: Any, nv: int, nf: int, new: np.ndarray) -> int:
    """Number the vertices the faces use in the order they first appear (``new``; -1:
    unused, possible after degenerate clips); returns how many there are."""
    FS, FV = P[1], P[2]
    for q in range(nv):
        new[q] = -1
    used = 0
    for k in range(FS[nf]):
        w = FV[k]
        if new[w] < 0:
            new[w] = used
            used += 1
    return used


@nb.njit(cache=True, nogil=True)
def _grow_output(out: Any, counts: Counts, used: int, P: Any, nf: int) -> Any:
    """``out`` with room for a cell of ``used`` vertices and ``nf`` faces after
    ``counts`` ``(vertices, faces, face vertices)`` written."""
    tv, tf, tfv = counts
    verts, face_offsets, face_verts, labels, areas, newell = out
    return (
        grow(verts, tv + used),
        grow(face_offsets, tf + nf + 1),
        grow(face_verts, tfv + P[1][nf]),
        grow(labels, tf + nf),
        grow(areas, tf + nf),
        grow(newell, tf + nf),
    )


@nb.njit(cache=True, nogil=True)
def _write_vertices(V: np.ndarray, nv: int, new: np.ndarray, verts: np.ndarray, tv: int) -> None:
    """The used vertices into ``verts`` from row ``tv``, in their new order."""
    for q in range(nv):
        w = new[q]
        if w >= 0:
            verts[tv + w, 0] = V[q, 0]
            verts[tv + w, 1] = V[q, 1]
            verts[tv + w, 2] = V[q, 2]


@nb.njit(cache=True, nogil=True)
def _write_faces(
    P: Any, nf: int, site: Point, new: np.ndarray, out: Any, counts: Counts
) -> tuple[int, float, float, float, float]:
    """The faces (renumbered vertices, label, area and Newell normal) into ``out`` after
    ``counts``; returns ``(face vertices written, 6 · volume, and the volume-weighted
    sums of the fan tetrahedra's corners about the site)``."""
    V, FS, FV, FL = P
    _, face_offsets, face_verts, labels, areas, newell = out
    _, tf, tfv = counts
    px, py, pz = site
    vol = 0.0
    cx = 0.0
    cy = 0.0
    cz = 0.0
    for f in range(nf):
        s0 = FS[f]
        L = FS[f + 1] - s0
        gx = 0.0
        gy = 0.0
        gz = 0.0
        for m in range(L):
            a = FV[s0 + m]
            b = FV[s0 + m + 1] if m + 1 < L else FV[s0]
            gx += (V[a, 1] - V[b, 1]) * (V[a, 2] + V[b, 2])
            gy += (V[a, 2] - V[b, 2]) * (V[a, 0] + V[b, 0])
            gz += (V[a, 0] - V[b, 0]) * (V[a, 1] + V[b, 1])
            face_verts[tfv + m] = new[a]
        tfv += L
        newell[tf + f, 0] = gx
        newell[tf + f, 1] = gy
        newell[tf + f, 2] = gz
        areas[tf + f] = 0.5 * np.sqrt(gx * gx + gy * gy + gz * gz)
        labels[tf + f] = FL[f, 0]
        face_offsets[tf + f + 1] = tfv
        v0 = FV[s0]
        ax = V[v0, 0] - px
        ay = V[v0, 1] - py
        az = V[v0, 2] - pz
        for m in range(1, L - 1):
            b = FV[s0 + m]
            c = FV[s0 + m + 1]
            bx = V[b, 0] - px
            by = V[b, 1] - py
            bz = V[b, 2] - pz
            ex = V[c, 0] - px
            ey = V[c, 1] - py
            ez = V[c, 2] - pz
            t6 = ax * (by * ez - bz * ey) - ay * (bx * ez - bz * ex) + az * (bx * ey - by * ex)
            vol += t6
            cx += t6 * (ax + bx + ex)
            cy += t6 * (ay + by + ey)
            cz += t6 * (az + bz + ez)
    return tfv, vol, cx, cy, cz


@nb.njit(cache=True, nogil=True)
def _append_cell(
    P: Any, nv: int, nf: int, site: Point, new: np.ndarray, out: Any, counts: Counts
) -> tuple[Any, Counts, tuple[float, float, float, float]]:
    """The cell in ``P`` appended to ``out`` (grown as needed): ``(out, counts, (6 ·
    volume, and the corner sums of :func:`_write_faces`))``."""
    used = _number_used(P, nv, nf, new)
    out = _grow_output(out, counts, used, P, nf)
    tv, tf, _ = counts
    _write_vertices(P[0], nv, new, out[0], tv)
    tfv, vol, cx, cy, cz = _write_faces(P, nf, site, new, out, counts)
    return out, (tv + used, tf + nf, tfv), (vol, cx, cy, cz)


@nb.njit(cache=True, nogil=True)
def voronoi_cells_kernel(
    sites: np.ndarray,
    cell_ids: np.ndarray,
    nbr_off: np.ndarray,
    nbr_idx: np.ndarray,
    exhaustive: bool,
    region: Any,
    eps: float,
) -> tuple[np.ndarray, ...]:
    """Compute the cells ``cell_ids``; cell ``cell_ids[c]`` is clipped by the sites
    ``nbr_idx[nbr_off[c]:nbr_off[c+1]]`` in that (nearest-first) order;
    ``exhaustive`` says the lists hold every site that can reach their cell. ``region``
    is a polytope buffer ``(vertices, face offsets, face vertices, labels (nf, 1))``
    holding just the region.

    Returns ``(status, rmax, cell_voff, verts, cell_foff, face_voff, face_verts,
    face_labels, face_areas, face_newell, volumes, centroids)`` indexed by position
    in ``cell_ids``; face vertex indices are local to their cell. A cell whose list
    ran out before the security radius closed it gets ``INCOMPLETE``; its output is
    the partial cell, so the caller can fetch every site that could still cut it (those
    closer to some vertex than the cell's own site is) and retry.
    """
    n = sites.shape[0]
    nc = cell_ids.shape[0]
    status = np.zeros(nc, dtype=np.int32)
    rmax = np.zeros(nc, dtype=np.float64)
    cell_voff = np.zeros(nc + 1, dtype=np.int64)
    cell_foff = np.zeros(nc + 1, dtype=np.int64)
    volumes = np.zeros(nc, dtype=np.float64)
    centroids = np.zeros((nc, 3), dtype=np.float64)
    out = _output_buffers(nc)
    buffers = _cell_buffers()
    counts = (0, 0, 0)
    for ci in range(nc):
        i = cell_ids[ci]
        nbrs = nbr_idx[nbr_off[ci] : nbr_off[ci + 1]]
        code, P, nv, nf, rmax2, reached = _clip_cell(sites, i, nbrs, region, buffers, eps)
        rmax[ci] = np.sqrt(rmax2)
        if code == OK and not (reached or exhaustive or nbrs.shape[0] >= n - 1):
            code = INCOMPLETE
        status[ci] = code
        if code in (OK, INCOMPLETE):
            px, py, pz = sites[i, 0], sites[i, 1], sites[i, 2]
            out, counts, sums = _append_cell(P, nv, nf, (px, py, pz), buffers[2][1], out, counts)
            vol, cx, cy, cz = sums
            volumes[ci] = vol / 6.0
            if vol > 0.0:
                centroids[ci, 0] = px + cx / (4.0 * vol)
                centroids[ci, 1] = py + cy / (4.0 * vol)
                centroids[ci, 2] = pz + cz / (4.0 * vol)
            else:
                status[ci] = ERR_EMPTY
        cell_voff[ci + 1] = counts[0]
        cell_foff[ci + 1] = counts[1]

    tv, tf, tfv = counts
    verts, face_offsets, face_verts, labels, areas, newell = out
    return (
        status,
        rmax,
        cell_voff,
        verts[:tv].copy(),
        cell_foff,
        face_offsets[: tf + 1].copy(),
        face_verts[:tfv].copy(),
        labels[:tf].copy(),
        areas[:tf].copy(),
        newell[:tf].copy(),
        volumes,
        centroids,
    )


@nb.njit(cache=True, nogil=True)
def block_rows(counts: np.ndarray, take: np.ndarray) -> np.ndarray:
    """Row indices that lay out the blocks ``take`` in that order, of blocks stored one
    after another (block ``b`` has ``counts[b]`` rows)."""
    starts = np.empty(counts.shape[0] + 1, dtype=np.int64)
    starts[0] = 0
    for b in range(counts.shape[0]):
        starts[b + 1] = starts[b] + counts[b]
    total = 0
    for t in take:
        total += counts[t]
    rows = np.empty(total, dtype=np.int64)
    w = 0
    for t in take:
        for r in range(starts[t], starts[t + 1]):
            rows[w] = r
            w += 1
    return rows
