"""Numba kernels of the fast cut's cap set-up: welded Voronoi vertex keys and face boxes.
This module is private; :mod:`cleave.engine.cut.fast` is its entry point.
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np

from cleave.engine.islands._islands_kernel import find_root, union_lower


@nb.njit(cache=True)
def weld_keys(
    vertices: np.ndarray, cvo: np.ndarray, broken: np.ndarray, first_key: int
) -> tuple[Any, ...]:
    """One key per Voronoi vertex of the broken cells, their copies within ``1e-9`` of
    the vertices' extent sharing it: ``(vkey, rows)``, the key of every cell-vertex row
    (-1 outside the broken cells; keys from ``first_key`` on, in the order of each
    group's lowest row) and the vertex row of every new key."""
    n_rows = vertices.shape[0]
    vkey = np.full(n_rows, -1, dtype=np.int64)
    m = 0
    for c in range(broken.shape[0]):
        if broken[c]:
            m += cvo[c + 1] - cvo[c]
    rows = np.empty(m, dtype=np.int64)
    q = 0
    for c in range(broken.shape[0]):
        if broken[c]:
            for v in range(cvo[c], cvo[c + 1]):
                rows[q] = v
                q += 1
    if m == 0:
        return vkey, rows
    lo0, lo1, lo2 = np.inf, np.inf, np.inf
    hi0, hi1, hi2 = -np.inf, -np.inf, -np.inf
    for i in range(m):
        v = rows[i]
        lo0 = min(lo0, vertices[v, 0])
        lo1 = min(lo1, vertices[v, 1])
        lo2 = min(lo2, vertices[v, 2])
        hi0 = max(hi0, vertices[v, 0])
        hi1 = max(hi1, vertices[v, 1])
        hi2 = max(hi2, vertices[v, 2])
    d0, d1, d2 = hi0 - lo0, hi1 - lo1, hi2 - lo2
    size = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    tol = 1e-9 * max(size, 1e-300)
    tol2 = tol * tol
    # pairs within tol (a sweep along x), joined into groups rooted at their lowest row
    xs = np.empty(m)
    for i in range(m):
        xs[i] = vertices[rows[i], 0]
    order = np.argsort(xs, kind="mergesort")
    parent = np.arange(m)
    for ii in range(m):
        i = order[ii]
        vi = rows[i]
        for jj in range(ii + 1, m):
            j = order[jj]
            vj = rows[j]
            if vertices[vj, 0] - vertices[vi, 0] > tol:
                break
            e0 = vertices[vj, 0] - vertices[vi, 0]
            e1 = vertices[vj, 1] - vertices[vi, 1]
            e2 = vertices[vj, 2] - vertices[vi, 2]
            if e0 * e0 + e1 * e1 + e2 * e2 <= tol2:
                union_lower(parent, i, j)
    rank = np.empty(m, dtype=np.int64)
    n_keys = 0
    for i in range(m):
        if find_root(parent, i) == i:
            rank[i] = n_keys
            n_keys += 1
    new_rows = np.empty(n_keys, dtype=np.int64)
    for i in range(m):
        root = find_root(parent, i)
        vkey[rows[i]] = first_key + rank[root]
        if root == i:
            new_rows[rank[i]] = rows[i]
    return vkey, new_rows


@nb.njit(cache=True)
def face_boxes(
    vertices: np.ndarray, cfo: np.ndarray, fvo: np.ndarray, fverts: np.ndarray, cvo: np.ndarray
) -> tuple[Any, ...]:
    """Bounding box ``(lo, hi)`` of every face polygon."""
    n_f = fvo.shape[0] - 1
    lo = np.empty((n_f, 3))
    hi = np.empty((n_f, 3))
    for c in range(cfo.shape[0] - 1):
        base = cvo[c]
        for f in range(cfo[c], cfo[c + 1]):
            for k in range(3):
                lo[f, k] = np.inf
                hi[f, k] = -np.inf
            for j in range(fvo[f], fvo[f + 1]):
                v = base + fverts[j]
                for k in range(3):
                    lo[f, k] = min(lo[f, k], vertices[v, k])
                    hi[f, k] = max(hi[f, k], vertices[v, k])
    return lo, hi


@nb.njit(cache=True)
def cap_faces(
    e_cell: np.ndarray,
    e_gen: np.ndarray,
    broken: np.ndarray,
    cfo: np.ndarray,
    fnb: np.ndarray,
    fv_lo: np.ndarray,
    fv_hi: np.ndarray,
    ref: np.ndarray,
    mlo: np.ndarray,
    mhi: np.ndarray,
) -> tuple[Any, ...]:
    """The faces that get a cap: every face row of a broken cell that the lower cell of
    the face builds (ascending). Returns ``(chained, lo, hi, order, query, owner, gen)``:
    the faces with chain edges, theirs being ``order[lo[i]:hi[i]]`` (the edges of the
    face's cell towards its generator, in edge order); the faces without any whose box
    meets the mesh box (to be tested for being inside); every face row's cell and
    generator (region ``k``: ``n + k``)."""
    n = broken.shape[0]
    n_f = fnb.shape[0]
    owner = np.empty(n_f, dtype=np.int64)
    gen = np.empty(n_f, dtype=np.int64)
    for c in range(n):
        for f in range(cfo[c], cfo[c + 1]):
            owner[f] = c
            g = fnb[f]
            gen[f] = g if g >= 0 else n + (-1 - g)
    # the edges of (cell, generator), grouped on the cell's first row towards it
    ne = e_cell.shape[0]
    row = np.empty(ne, dtype=np.int64)
    count = np.zeros(n_f + 1, dtype=np.int64)
    for i in range(ne):
        c = e_cell[i]
        row[i] = -1
        for f in range(cfo[c], cfo[c + 1]):
            if gen[f] == e_gen[i]:
                row[i] = f
                count[f + 1] += 1
                break
    for f in range(n_f):
        count[f + 1] += count[f]
    order = np.empty(count[n_f], dtype=np.int64)
    fill = count[:-1].copy()
    for i in range(ne):
        f = row[i]
        if f >= 0:
            order[fill[f]] = i
            fill[f] += 1
    chained = np.empty(n_f, dtype=np.int64)
    lo = np.empty(n_f, dtype=np.int64)
    hi = np.empty(n_f, dtype=np.int64)
    query = np.empty(n_f, dtype=np.int64)
    n_c = 0
    n_q = 0
    for f in range(n_f):
        c = owner[f]
        g = gen[f]
        if not broken[c] or (g < n and broken[g] and g < c):
            continue
        first = -1
        for h in range(cfo[c], cfo[c + 1]):
            if gen[h] == g:
                first = h
                break
        if count[first + 1] > count[first]:
            chained[n_c] = f
            lo[n_c] = count[first]
            hi[n_c] = count[first + 1]
            n_c += 1
            continue
        touch = True
        for k in range(3):
            if not (fv_hi[f, k] - ref[k] >= mlo[k] and fv_lo[f, k] - ref[k] <= mhi[k]):
                touch = False
        if touch:
            query[n_q] = f
            n_q += 1
    return chained[:n_c], lo[:n_c], hi[:n_c], order, query[:n_q], owner, gen
