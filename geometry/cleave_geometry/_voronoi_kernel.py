"""Numba kernel: bounded 3-D Voronoi cells by successive half-space clipping.

Each cell starts as the region polytope and is clipped by the bisector planes of
its neighbours, nearest first, until no remaining site can reach it (the
"security radius" test used by voro++). Polytopes are kept as a vertex array and
faces as cyclic vertex lists with outward (counter-clockwise seen from outside)
winding; every face carries a label: the neighbour site index (>= 0) or
``-1 - k`` for region plane ``k``.

This module is private; :mod:`cleave_geometry.voronoi` is the public entry point.
"""

from __future__ import annotations

import numba as nb
import numpy as np

MAX_V = 4096
MAX_F = 2048
MAX_FV = 16384
MAX_CUT = 1024

# Status codes returned per cell.
OK = 0
ERR_EMPTY = 1
ERR_OVERFLOW = 2
ERR_TOPOLOGY = 3
INCOMPLETE = 4


@nb.njit(cache=True, nogil=True, inline="always")
def _cut_vertex(
    vx: np.ndarray,
    side: np.ndarray,
    a: int,
    b: int,
    vx2: np.ndarray,
    nv2: int,
    cut_a: np.ndarray,
    cut_b: np.ndarray,
    cut_v: np.ndarray,
    ncut: int,
) -> tuple[int, int, int]:
    """The vertex where edge ``a`` (inside) → ``b`` (outside) crosses the plane, made once
    per edge (both faces of the edge share it). Returns ``(index in B, nv2, ncut)``;
    index -1 on overflow."""
    for c in range(ncut):
        if cut_a[c] == a and cut_b[c] == b:
            return cut_v[c], nv2, ncut
    if nv2 >= MAX_V or ncut >= MAX_CUT:
        return -1, nv2, ncut
    t = side[a] / (side[a] - side[b])
    vx2[nv2, 0] = vx[a, 0] + t * (vx[b, 0] - vx[a, 0])
    vx2[nv2, 1] = vx[a, 1] + t * (vx[b, 1] - vx[a, 1])
    vx2[nv2, 2] = vx[a, 2] + t * (vx[b, 2] - vx[a, 2])
    cut_a[ncut] = a
    cut_b[ncut] = b
    cut_v[ncut] = nv2
    return nv2, nv2 + 1, ncut + 1


@nb.njit(cache=True, nogil=True, inline="always")
def _clip(
    vx: np.ndarray,
    nv: int,
    fstart: np.ndarray,
    flen: np.ndarray,
    fvert: np.ndarray,
    flab: np.ndarray,
    nf: int,
    nx: float,
    ny: float,
    nz: float,
    d: float,
    label: int,
    eps: float,
    vx2: np.ndarray,
    fstart2: np.ndarray,
    flen2: np.ndarray,
    fvert2: np.ndarray,
    flab2: np.ndarray,
    side: np.ndarray,
    newidx: np.ndarray,
    cut_a: np.ndarray,
    cut_b: np.ndarray,
    cut_v: np.ndarray,
    cap_from: np.ndarray,
    cap_to: np.ndarray,
) -> tuple[int, int, int, int]:
    """Clip polytope A by ``n.x <= d`` into buffers B.

    Returns ``(code, nv2, nf2, changed)``; ``changed == 0`` means nothing was
    outside and B was not written.
    """
    n_out = 0
    n_strict_in = 0
    for i in range(nv):
        s = vx[i, 0] * nx + vx[i, 1] * ny + vx[i, 2] * nz - d
        side[i] = s
        if s > eps:
            n_out += 1
        elif s < -eps:
            n_strict_in += 1
    if n_out == 0:
        return OK, nv, nf, 0
    if n_strict_in == 0:
        return ERR_EMPTY, 0, 0, 0

    nv2 = 0
    for i in range(nv):
        if side[i] <= eps:
            vx2[nv2, 0] = vx[i, 0]
            vx2[nv2, 1] = vx[i, 1]
            vx2[nv2, 2] = vx[i, 2]
            newidx[i] = nv2
            nv2 += 1
        else:
            newidx[i] = -1

    ncut = 0
    ncap = 0
    nf2 = 0
    wp = 0
    for f in range(nf):
        start = fstart[f]
        length = flen[f]
        face_begin = wp
        exit_v = -1
        enter_v = -1
        nxt = fvert[start]
        for k in range(length):
            cur = nxt
            nxt = fvert[start + k + 1] if k + 1 < length else fvert[start]
            cin = side[cur] <= eps
            nin = side[nxt] <= eps
            if cin:
                if wp >= MAX_FV:
                    return ERR_OVERFLOW, 0, 0, 0
                fvert2[wp] = newidx[cur]
                wp += 1
            if cin and not nin:
                if side[cur] >= -eps:
                    exit_v = newidx[cur]
                else:
                    found, nv2, ncut = _cut_vertex(
                        vx, side, cur, nxt, vx2, nv2, cut_a, cut_b, cut_v, ncut
                    )
                    if found < 0 or wp >= MAX_FV:
                        return ERR_OVERFLOW, 0, 0, 0
                    fvert2[wp] = found
                    wp += 1
                    exit_v = found
            elif (not cin) and nin:
                if side[nxt] >= -eps:
                    enter_v = newidx[nxt]
                else:
                    found, nv2, ncut = _cut_vertex(
                        vx, side, nxt, cur, vx2, nv2, cut_a, cut_b, cut_v, ncut
                    )
                    if found < 0 or wp >= MAX_FV:
                        return ERR_OVERFLOW, 0, 0, 0
                    fvert2[wp] = found
                    wp += 1
                    enter_v = found
        if wp - face_begin >= 3:
            if nf2 >= MAX_F:
                return ERR_OVERFLOW, 0, 0, 0
            fstart2[nf2] = face_begin
            flen2[nf2] = wp - face_begin
            flab2[nf2] = flab[f]
            nf2 += 1
        else:
            wp = face_begin
        if exit_v >= 0 and enter_v >= 0 and exit_v != enter_v:
            if ncap >= MAX_CUT:
                return ERR_OVERFLOW, 0, 0, 0
            cap_from[ncap] = enter_v
            cap_to[ncap] = exit_v
            ncap += 1

    if ncap >= 3:
        if nf2 >= MAX_F or wp + ncap > MAX_FV:
            return ERR_OVERFLOW, 0, 0, 0
        face_begin = wp
        cur = cap_from[0]
        for _ in range(ncap):
            fvert2[wp] = cur
            wp += 1
            nxt = -1
            for c in range(ncap):
                if cap_from[c] == cur:
                    nxt = cap_to[c]
                    break
            if nxt < 0:
                return ERR_TOPOLOGY, 0, 0, 0
            cur = nxt
        if cur != cap_from[0]:
            return ERR_TOPOLOGY, 0, 0, 0
        fstart2[nf2] = face_begin
        flen2[nf2] = ncap
        flab2[nf2] = label
        nf2 += 1
    return OK, nv2, nf2, 1


@nb.njit(cache=True, nogil=True)
def _grow_rows(a: np.ndarray, need: int) -> np.ndarray:
    if need <= a.shape[0]:
        return a
    cap = max(need, 2 * a.shape[0])
    b = np.empty((cap, a.shape[1]), dtype=a.dtype)
    b[: a.shape[0]] = a
    return b


@nb.njit(cache=True, nogil=True)
def _grow_1d(a: np.ndarray, need: int) -> np.ndarray:
    if need <= a.shape[0]:
        return a
    cap = max(need, 2 * a.shape[0])
    b = np.empty(cap, dtype=a.dtype)
    b[: a.shape[0]] = a
    return b


@nb.njit(cache=True, nogil=True)
def voronoi_cells_kernel(
    sites: np.ndarray,
    cell_ids: np.ndarray,
    nbr_off: np.ndarray,
    nbr_idx: np.ndarray,
    exhaustive: bool,
    region_vx: np.ndarray,
    region_fstart: np.ndarray,
    region_flen: np.ndarray,
    region_fvert: np.ndarray,
    region_flab: np.ndarray,
    eps: float,
) -> tuple[
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
]:
    """Compute the cells ``cell_ids``; cell ``cell_ids[c]`` is clipped by the sites
    ``nbr_idx[nbr_off[c]:nbr_off[c+1]]`` in that (nearest-first) order;
    ``exhaustive`` says the lists hold every site that can reach their cell.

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
    verts = np.empty((nc * 32 + 64, 3), dtype=np.float64)
    face_voff_l = np.empty(nc * 20 + 64, dtype=np.int64)
    face_verts = np.empty(nc * 110 + 256, dtype=np.int32)
    face_labels = np.empty(nc * 20 + 64, dtype=np.int32)
    face_areas = np.empty(nc * 20 + 64, dtype=np.float64)
    face_newell = np.empty((nc * 20 + 64, 3), dtype=np.float64)
    volumes = np.zeros(nc, dtype=np.float64)
    centroids = np.zeros((nc, 3), dtype=np.float64)

    vxA = np.empty((MAX_V, 3))
    vxB = np.empty((MAX_V, 3))
    fsA = np.empty(MAX_F, dtype=np.int64)
    fsB = np.empty(MAX_F, dtype=np.int64)
    flA = np.empty(MAX_F, dtype=np.int64)
    flB = np.empty(MAX_F, dtype=np.int64)
    fvA = np.empty(MAX_FV, dtype=np.int64)
    fvB = np.empty(MAX_FV, dtype=np.int64)
    fbA = np.empty(MAX_F, dtype=np.int64)
    fbB = np.empty(MAX_F, dtype=np.int64)
    side = np.empty(MAX_V)
    newidx = np.empty(MAX_V, dtype=np.int64)
    cut_a = np.empty(MAX_CUT, dtype=np.int64)
    cut_b = np.empty(MAX_CUT, dtype=np.int64)
    cut_v = np.empty(MAX_CUT, dtype=np.int64)
    cap_from = np.empty(MAX_CUT, dtype=np.int64)
    cap_to = np.empty(MAX_CUT, dtype=np.int64)

    rnv = region_vx.shape[0]
    rnf = region_fstart.shape[0]
    rfv = region_fvert.shape[0]

    tv = 0  # total vertices written
    tf = 0  # total faces written
    tfv = 0  # total face-vertex entries written
    face_voff_l[0] = 0
    for ci in range(nc):
        i = cell_ids[ci]
        px = sites[i, 0]
        py = sites[i, 1]
        pz = sites[i, 2]
        vx = vxA
        fs = fsA
        fl = flA
        fv = fvA
        fb = fbA
        vx2 = vxB
        fs2 = fsB
        fl2 = flB
        fv2 = fvB
        fb2 = fbB
        for q in range(rnv):
            vx[q, 0] = region_vx[q, 0]
            vx[q, 1] = region_vx[q, 1]
            vx[q, 2] = region_vx[q, 2]
        for q in range(rnf):
            fs[q] = region_fstart[q]
            fl[q] = region_flen[q]
            fb[q] = region_flab[q]
        for q in range(rfv):
            fv[q] = region_fvert[q]
        nv = rnv
        nf = rnf
        rmax2 = 0.0
        for q in range(nv):
            dx = vx[q, 0] - px
            dy = vx[q, 1] - py
            dz = vx[q, 2] - pz
            r2 = dx * dx + dy * dy + dz * dz
            if r2 > rmax2:
                rmax2 = r2

        code = OK
        complete = exhaustive or nbr_off[ci + 1] - nbr_off[ci] >= n - 1
        for m in range(nbr_off[ci], nbr_off[ci + 1]):
            j = nbr_idx[m]
            qx = sites[j, 0] - px
            qy = sites[j, 1] - py
            qz = sites[j, 2] - pz
            dd = qx * qx + qy * qy + qz * qz
            if dd >= 4.0 * rmax2 * (1.0 + 1e-9) + 4.0 * eps:
                complete = True
                break
            norm = np.sqrt(dd)
            nx = qx / norm
            ny = qy / norm
            nz = qz / norm
            d = nx * (px + 0.5 * qx) + ny * (py + 0.5 * qy) + nz * (pz + 0.5 * qz)
            # Most candidate planes miss the cell: test cheaply before clipping.
            cuts = False
            for q in range(nv):
                if vx[q, 0] * nx + vx[q, 1] * ny + vx[q, 2] * nz - d > eps:
                    cuts = True
                    break
            if not cuts:
                continue
            code, nv2, nf2, changed = _clip(
                vx,
                nv,
                fs,
                fl,
                fv,
                fb,
                nf,
                nx,
                ny,
                nz,
                d,
                j,
                eps,
                vx2,
                fs2,
                fl2,
                fv2,
                fb2,
                side,
                newidx,
                cut_a,
                cut_b,
                cut_v,
                cap_from,
                cap_to,
            )
            if code != OK:
                break
            if changed == 1:
                vx, vx2 = vx2, vx
                fs, fs2 = fs2, fs
                fl, fl2 = fl2, fl
                fv, fv2 = fv2, fv
                fb, fb2 = fb2, fb
                nv = nv2
                nf = nf2
                rmax2 = 0.0
                for q in range(nv):
                    dx = vx[q, 0] - px
                    dy = vx[q, 1] - py
                    dz = vx[q, 2] - pz
                    r2 = dx * dx + dy * dy + dz * dz
                    if r2 > rmax2:
                        rmax2 = r2
        rmax[ci] = np.sqrt(rmax2)
        if code == OK and not complete:
            code = INCOMPLETE
        status[ci] = code
        if code != OK and code != INCOMPLETE:
            cell_voff[ci + 1] = tv
            cell_foff[ci + 1] = tf
            continue

        # Drop vertices no face references (possible after degenerate clips).
        for q in range(nv):
            newidx[q] = -1
        used = 0
        for f in range(nf):
            for m in range(fl[f]):
                w = fv[fs[f] + m]
                if newidx[w] < 0:
                    newidx[w] = used
                    used += 1
        verts = _grow_rows(verts, tv + used)
        for q in range(nv):
            w = newidx[q]
            if w >= 0:
                verts[tv + w, 0] = vx[q, 0]
                verts[tv + w, 1] = vx[q, 1]
                verts[tv + w, 2] = vx[q, 2]
        face_voff_l = _grow_1d(face_voff_l, tf + nf + 1)
        face_labels = _grow_1d(face_labels, tf + nf)
        face_areas = _grow_1d(face_areas, tf + nf)
        face_newell = _grow_rows(face_newell, tf + nf)
        total_len = 0
        for f in range(nf):
            total_len += fl[f]
        face_verts = _grow_1d(face_verts, tfv + total_len)

        vol = 0.0
        cx = 0.0
        cy = 0.0
        cz = 0.0
        for f in range(nf):
            s0 = fs[f]
            L = fl[f]
            gx = 0.0
            gy = 0.0
            gz = 0.0
            for m in range(L):
                a = fv[s0 + m]
                b = fv[s0 + m + 1] if m + 1 < L else fv[s0]
                gx += (vx[a, 1] - vx[b, 1]) * (vx[a, 2] + vx[b, 2])
                gy += (vx[a, 2] - vx[b, 2]) * (vx[a, 0] + vx[b, 0])
                gz += (vx[a, 0] - vx[b, 0]) * (vx[a, 1] + vx[b, 1])
                face_verts[tfv + m] = newidx[a]
            tfv += L
            face_newell[tf + f, 0] = gx
            face_newell[tf + f, 1] = gy
            face_newell[tf + f, 2] = gz
            face_areas[tf + f] = 0.5 * np.sqrt(gx * gx + gy * gy + gz * gz)
            face_labels[tf + f] = fb[f]
            face_voff_l[tf + f + 1] = tfv
            v0 = fv[s0]
            ax = vx[v0, 0] - px
            ay = vx[v0, 1] - py
            az = vx[v0, 2] - pz
            for m in range(1, L - 1):
                b = fv[s0 + m]
                c = fv[s0 + m + 1]
                bx = vx[b, 0] - px
                by = vx[b, 1] - py
                bz = vx[b, 2] - pz
                ex = vx[c, 0] - px
                ey = vx[c, 1] - py
                ez = vx[c, 2] - pz
                t6 = ax * (by * ez - bz * ey) - ay * (bx * ez - bz * ex) + az * (bx * ey - by * ex)
                vol += t6
                cx += t6 * (ax + bx + ex)
                cy += t6 * (ay + by + ey)
                cz += t6 * (az + bz + ez)
        tv += used
        tf += nf
        cell_voff[ci + 1] = tv
        cell_foff[ci + 1] = tf
        volumes[ci] = vol / 6.0
        if vol > 0.0:
            centroids[ci, 0] = px + cx / (4.0 * vol)
            centroids[ci, 1] = py + cy / (4.0 * vol)
            centroids[ci, 2] = pz + cz / (4.0 * vol)
        else:
            status[ci] = ERR_EMPTY

    return (
        status,
        rmax,
        cell_voff,
        verts[:tv].copy(),
        cell_foff,
        face_voff_l[: tf + 1].copy(),
        face_verts[:tfv].copy(),
        face_labels[:tf].copy(),
        face_areas[:tf].copy(),
        face_newell[:tf].copy(),
        volumes,
        centroids,
    )
