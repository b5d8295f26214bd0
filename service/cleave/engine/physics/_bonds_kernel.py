"""Numba kernel: contact pairs of the fragments' cut triangles."""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np

from cleave.engine.physics._kdop_kernel import triangle_area


@nb.njit(cache=True, nogil=True)
def contact_pairs(
    pos: np.ndarray,
    tri: np.ndarray,
    cut: np.ndarray,
    key: np.ndarray,
    voff: np.ndarray,
    toff: np.ndarray,
    tol: float,
) -> Any:
    """``(a, b, area)`` for every two pieces whose cut triangles on one contact surface
    (same ``key``) have overlapping bounding boxes (``tol`` slack): the smaller of the
    two sides' areas on it. Piece ``i`` has vertices ``pos[voff[i]:voff[i + 1]]`` and
    triangles ``tri[toff[i]:toff[i + 1]]`` (indexing them); ``key`` is per triangle."""
    k = voff.shape[0] - 1
    m = 0
    for t in range(tri.shape[0]):
        if cut[t]:
            m += 1
    owner = np.empty(m, dtype=np.int64)
    gkey = np.empty(m, dtype=np.int64)
    area = np.empty(m)
    lo = np.empty((m, 3))
    hi = np.empty((m, 3))
    r = 0
    for i in range(k):
        b = voff[i]
        for t in range(toff[i], toff[i + 1]):
            if not cut[t]:
                continue
            i0, i1, i2 = b + tri[t, 0], b + tri[t, 1], b + tri[t, 2]
            area[r] = triangle_area(pos, i0, i1, i2)
            for d in range(3):
                lo[r, d] = min(pos[i0, d], pos[i1, d], pos[i2, d])
                hi[r, d] = max(pos[i0, d], pos[i1, d], pos[i2, d])
            owner[r] = i
            gkey[r] = key[t]
            r += 1
    # groups: one per (key, owner), in key order
    order = np.argsort(gkey * (k + 1) + owner, kind="mergesort")
    g_key = np.empty(m, dtype=np.int64)
    g_own = np.empty(m, dtype=np.int64)
    g_area = np.zeros(m)
    g_lo = np.empty((m, 3))
    g_hi = np.empty((m, 3))
    ng = 0
    for s in range(m):
        j = order[s]
        if ng == 0 or gkey[j] != g_key[ng - 1] or owner[j] != g_own[ng - 1]:
            g_key[ng] = gkey[j]
            g_own[ng] = owner[j]
            for d in range(3):
                g_lo[ng, d] = lo[j, d]
                g_hi[ng, d] = hi[j, d]
            ng += 1
        g = ng - 1
        g_area[g] += area[j]
        for d in range(3):
            g_lo[g, d] = min(g_lo[g, d], lo[j, d])
            g_hi[g, d] = max(g_hi[g, d], hi[j, d])
    pa = np.empty(ng * 4 + 16, dtype=np.int64)
    pb = np.empty(ng * 4 + 16, dtype=np.int64)
    parea = np.empty(ng * 4 + 16)
    npair = 0
    s0 = 0
    while s0 < ng:
        s1 = s0 + 1
        while s1 < ng and g_key[s1] == g_key[s0]:
            s1 += 1
        for x in range(s0, s1):
            for y in range(x + 1, s1):
                apart = False
                for d in range(3):
                    if g_hi[x, d] < g_lo[y, d] - tol or g_hi[y, d] < g_lo[x, d] - tol:
                        apart = True
                if apart:
                    continue
                if npair == pa.shape[0]:
                    pa = np.concatenate((pa, np.empty(pa.shape[0], dtype=np.int64)))
                    pb = np.concatenate((pb, np.empty(pb.shape[0], dtype=np.int64)))
                    parea = np.concatenate((parea, np.empty(parea.shape[0])))
                pa[npair] = g_own[x]
                pb[npair] = g_own[y]
                parea[npair] = min(g_area[x], g_area[y])
                npair += 1
        s0 = s1
    return pa[:npair], pb[:npair], parea[:npair]
