"""Numba kernels of the fast cut's region building, over all regions at once.

A *region* is a planar area inside a convex polygon: the remainder's part of a split
mesh triangle, or a cap (a cell face ∩ the mesh volume). Each is described by flat
arrays with CSR offsets:

* corners: ``corner_off`` (R + 1), ``corner_keys``, ``corner_pos`` (the convex polygon,
  counter-clockwise about the region's normal);
* chains: ``edge_off`` (R + 1), ``e_from``/``e_to`` (directed edges with the region on
  their left) and ``b_from``/``b_to`` (the polygon edge an end point lies on, -1 if
  none);
* ``inside`` (R): with no chain end on the boundary, whether the whole polygon boundary
  belongs to the region.

:func:`walk` turns them into boundary loops (key lists; outer loops counter-clockwise,
holes clockwise): where a chain ends on the polygon's boundary, the loop continues
counter-clockwise along the boundary to the next chain start. This module is private;
:mod:`cleave.engine.cut.fast` is its entry point.
"""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np

from cleave_geometry.buffers import grow

#: Status codes of :func:`walk` and :func:`cap_regions` (0: fine).
WALK_ERRORS = {
    1: "two chain edges leave one point",
    2: "unbalanced chain ends",
    3: "a chain ends off the polygon boundary",
    4: "a chain ends on a polygon corner",
    5: "two chain ends follow each other on the boundary",
    6: "runaway loop",
    7: "a loop does not close",
    8: "a face edge without a unique neighbour face",
}


@nb.njit(cache=True)
def _remainder_vertex(tris: np.ndarray, labels: np.ndarray, broken: np.ndarray) -> np.ndarray:
    """Per triangle: whether one of its vertices stays in the remainder (no cell, or an
    unbroken one)."""
    n_t = tris.shape[0]
    rem_vertex = np.zeros(n_t, dtype=np.bool_)
    for t in range(n_t):
        for j in range(3):
            lb = labels[tris[t, j]]
            if lb < 0 or not broken[lb]:
                rem_vertex[t] = True
                break
    return rem_vertex


@nb.njit(cache=True)
def _remainder_edges(
    e_tri: np.ndarray, e_gen: np.ndarray, broken: np.ndarray, n_t: int
) -> tuple[np.ndarray, np.ndarray]:
    """``(sel, start)``: the cap-boundary edge rows facing the remainder, grouped by
    triangle (stable), and each triangle's start among them (``n_t + 1``)."""
    n = broken.shape[0]
    ne = e_tri.shape[0]
    sel = np.empty(ne, dtype=np.int64)
    ns = 0
    for r in range(ne):
        g = e_gen[r]
        if g >= n or not broken[g]:
            sel[ns] = r
            ns += 1
    sel = sel[:ns]
    sel = sel[np.argsort(e_tri[sel], kind="mergesort")]
    count = np.zeros(n_t + 1, dtype=np.int64)
    for i in range(ns):
        count[e_tri[sel[i]] + 1] += 1
    return sel, np.cumsum(count)


@nb.njit(cache=True)
def _remainder_triangles(
    start: np.ndarray, crossing: np.ndarray, rem_vertex: np.ndarray
) -> np.ndarray:
    """The triangles with a remainder region: chain edges on them, or crossed by a cell
    boundary with a vertex in the remainder (ascending)."""
    n_t = rem_vertex.shape[0]
    n_r = 0
    for t in range(n_t):
        if start[t + 1] > start[t] or (crossing[t] and rem_vertex[t]):
            n_r += 1
    r_tri = np.empty(n_r, dtype=np.int64)
    r = 0
    for t in range(n_t):
        if start[t + 1] > start[t] or (crossing[t] and rem_vertex[t]):
            r_tri[r] = t
            r += 1
    return r_tri


@nb.njit(cache=True)
def _triangle_side(kind: int, lo: int, hi: int, u0: int, u1: int, u2: int) -> int:
    """The edge of the triangle ``u0, u1, u2`` (``j``: corner ``j`` -> ``j + 1``) that a
    key ``(kind, lo, hi, ...)`` lies on (a mesh-edge key, kind 1), -1 if none."""
    corners = (u0, u1, u2)
    which = -1
    if kind == 1:
        for j in range(3):
            u = corners[j]
            w = corners[(j + 1) % 3]
            if min(u, w) == lo and max(u, w) == hi:
                which = j
    return which


@nb.njit(cache=True)
def rem_regions(
    tris: np.ndarray,
    labels: np.ndarray,
    broken: np.ndarray,
    keys: np.ndarray,
    p: np.ndarray,
    e_tri: np.ndarray,
    e_gen: np.ndarray,
    e_from: np.ndarray,
    e_to: np.ndarray,
    crossing: np.ndarray,
) -> tuple[Any, ...]:
    """The remainder's region of every split triangle that has one (ascending triangle
    order): ``(tri, corner_off, corner_keys, corner_pos, edge_off, e_from, e_to, b_from,
    b_to, inside)``."""
    n_t = tris.shape[0]
    rem_vertex = _remainder_vertex(tris, labels, broken)
    sel, start = _remainder_edges(e_tri, e_gen, broken, n_t)
    ns = sel.shape[0]
    r_tri = _remainder_triangles(start, crossing, rem_vertex)
    n_r = r_tri.shape[0]
    corner_off = np.arange(n_r + 1) * 3
    corner_keys = np.empty(3 * n_r, dtype=np.int64)
    corner_pos = np.empty((3 * n_r, 3))
    edge_off = np.zeros(n_r + 1, dtype=np.int64)
    ef = np.empty(ns, dtype=np.int64)
    et = np.empty(ns, dtype=np.int64)
    bf = np.empty(ns, dtype=np.int64)
    bt = np.empty(ns, dtype=np.int64)
    inside = np.empty(n_r, dtype=np.bool_)
    q = 0
    for r in range(n_r):
        t = r_tri[r]
        for j in range(3):
            v = tris[t, j]
            corner_keys[3 * r + j] = v
            corner_pos[3 * r + j, 0] = p[v, 0]
            corner_pos[3 * r + j, 1] = p[v, 1]
            corner_pos[3 * r + j, 2] = p[v, 2]
        u0, u1, u2 = tris[t, 0], tris[t, 1], tris[t, 2]
        for i in range(start[t], start[t + 1]):
            row = sel[i]
            ka = ef[q] = e_from[row]
            kb = et[q] = e_to[row]
            bf[q] = _triangle_side(keys[ka, 0], keys[ka, 1], keys[ka, 2], u0, u1, u2)
            bt[q] = _triangle_side(keys[kb, 0], keys[kb, 1], keys[kb, 2], u0, u1, u2)
            q += 1
        edge_off[r + 1] = q
        inside[r] = rem_vertex[t]
    return r_tri, corner_off, corner_keys, corner_pos, edge_off, ef, et, bf, bt, inside


@nb.njit(cache=True)
def _face_edge_generators(
    f: int,
    c: int,
    g: int,
    cfo: np.ndarray,
    fvo: np.ndarray,
    fverts: np.ndarray,
    gen: np.ndarray,
    edge_gen: np.ndarray,
) -> bool:
    """``edge_gen[i]``: the generator of the face that edge ``i`` (corner ``i`` -> ``i +
    1``) of face ``f`` (of cell ``c``, towards ``g``) shares with cell ``c``: the one
    other face holding both its corners; False when an edge has none, or several."""
    f0 = fvo[f]
    m = fvo[f + 1] - f0
    for i in range(m):
        va = fverts[f0 + i]
        vb = fverts[f0 + (i + 1) % m]
        found = -1
        cnt = 0
        for h in range(cfo[c], cfo[c + 1]):
            gh = gen[h]
            if h == f or gh in (g, c):
                continue
            has_a = False
            has_b = False
            for j in range(fvo[h], fvo[h + 1]):
                if fverts[j] == va:
                    has_a = True
                if fverts[j] == vb:
                    has_b = True
            if has_a and has_b:
                if cnt == 0:
                    found = gh
                    cnt = 1
                elif gh != found:
                    cnt = 2
        if cnt != 1:
            return False
        edge_gen[i] = found
    return True


@nb.njit(cache=True)
def _cap_chain_edges(
    s0: int,
    s1: int,
    q: int,
    order: np.ndarray,
    e_from: np.ndarray,
    e_to: np.ndarray,
    keys: np.ndarray,
    c: int,
    g: int,
    edge_gen: np.ndarray,
    m: int,
    ef: np.ndarray,
    et: np.ndarray,
    bf: np.ndarray,
    bt: np.ndarray,
) -> None:
    """Copy the chain edges ``order[s0:s1]`` of the face of cell ``c`` towards ``g`` to
    rows ``q`` on, with the polygon edge (of ``m``, generators ``edge_gen``) each end
    lies on: a Voronoi-edge key of ``c``, ``g`` and that edge's generator, else -1."""
    for s in range(s0, s1):
        row = order[s]
        ef[q] = e_from[row]
        et[q] = e_to[row]
        for side in range(2):
            k = ef[q] if side == 0 else et[q]
            which = -1
            if keys[k, 0] == 2:
                k2, k3, k4 = keys[k, 2], keys[k, 3], keys[k, 4]
                has_c = k2 == c or k3 == c or k4 == c
                has_g = k2 == g or k3 == g or k4 == g
                if has_c and has_g:
                    h = k2 + k3 + k4 - c - g
                    for i in range(m):
                        if edge_gen[i] == h:
                            which = i
            if side == 0:
                bf[q] = which
            else:
                bt[q] = which
        q += 1


@nb.njit(cache=True)
def cap_regions(
    faces: np.ndarray,
    e_lo: np.ndarray,
    e_hi: np.ndarray,
    order: np.ndarray,
    e_from: np.ndarray,
    e_to: np.ndarray,
    keys: np.ndarray,
    owner: np.ndarray,
    gen: np.ndarray,
    cfo: np.ndarray,
    fvo: np.ndarray,
    fverts: np.ndarray,
    cvo: np.ndarray,
    verts: np.ndarray,
    vkey: np.ndarray,
) -> tuple[Any, ...]:
    """The cap region of every face row in ``faces`` (its chain edges: ``order[e_lo[i]:
    e_hi[i]]``): ``(status, bad, corner_off, corner_keys, corner_pos, edge_off, e_from,
    e_to, b_from, b_to)``; ``status`` 8 when a face edge has no unique neighbour face
    (``bad``: the region)."""
    n_r = faces.shape[0]
    corner_off = np.zeros(n_r + 1, dtype=np.int64)
    edge_off = np.zeros(n_r + 1, dtype=np.int64)
    for r in range(n_r):
        f = faces[r]
        corner_off[r + 1] = corner_off[r] + fvo[f + 1] - fvo[f]
        edge_off[r + 1] = edge_off[r] + e_hi[r] - e_lo[r]
    corner_keys = np.empty(corner_off[n_r], dtype=np.int64)
    corner_pos = np.empty((corner_off[n_r], 3))
    ne = edge_off[n_r]
    ef = np.empty(ne, dtype=np.int64)
    et = np.empty(ne, dtype=np.int64)
    bf = np.empty(ne, dtype=np.int64)
    bt = np.empty(ne, dtype=np.int64)
    edge_gen = np.empty(max(1, fverts.shape[0]), dtype=np.int64)
    for r in range(n_r):
        f = faces[r]
        c = owner[f]
        g = gen[f]
        f0 = fvo[f]
        m = fvo[f + 1] - f0
        base = cvo[c]
        for i in range(m):
            v = base + fverts[f0 + i]
            corner_keys[corner_off[r] + i] = vkey[v]
            corner_pos[corner_off[r] + i, 0] = verts[v, 0]
            corner_pos[corner_off[r] + i, 1] = verts[v, 1]
            corner_pos[corner_off[r] + i, 2] = verts[v, 2]
        if not _face_edge_generators(f, c, g, cfo, fvo, fverts, gen, edge_gen):
            return 8, r, corner_off, corner_keys, corner_pos, edge_off, ef, et, bf, bt
        _cap_chain_edges(
            e_lo[r],
            e_hi[r],
            edge_off[r],
            order,
            e_from,
            e_to,
            keys,
            c,
            g,
            edge_gen,
            m,
            ef,
            et,
            bf,
            bt,
        )
    return 0, -1, corner_off, corner_keys, corner_pos, edge_off, ef, et, bf, bt


@nb.njit(cache=True)
def _ev_less(
    ei: np.ndarray, et_: np.ndarray, ek: np.ndarray, ekey: np.ndarray, x: int, y: int
) -> bool:
    """Event ``x`` sorts before event ``y``: by (edge, parameter, kind, key)."""
    if ei[x] != ei[y]:
        return bool(ei[x] < ei[y])
    if et_[x] != et_[y]:
        return bool(et_[x] < et_[y])
    if ek[x] != ek[y]:
        return bool(ek[x] < ek[y])
    return bool(ekey[x] < ekey[y])


@nb.njit(cache=True)
def _link_chains(
    e0: int, e1: int, e_from: np.ndarray, e_to: np.ndarray, out_edge: np.ndarray, has_in: np.ndarray
) -> bool:
    """Mark the chain edge leaving each point of edges ``e0:e1`` and the points with an
    incoming one; False when two edges leave one point."""
    for i in range(e0, e1):
        k = e_from[i]
        if out_edge[k] >= 0:
            return False
        out_edge[k] = i
        has_in[e_to[i]] = True
    return True


@nb.njit(cache=True)
def _chain_ends(
    e0: int,
    e1: int,
    e_from: np.ndarray,
    e_to: np.ndarray,
    b_from: np.ndarray,
    b_to: np.ndarray,
    out_edge: np.ndarray,
    has_in: np.ndarray,
    end_no: np.ndarray,
    ev_i: np.ndarray,
    ev_k: np.ndarray,
    ev_key: np.ndarray,
) -> tuple[int, int, int]:
    """The chain starts (kind 1) then the chain ends (kind 2, numbered in ``end_no``) of
    edges ``e0:e1`` as events on their polygon edge: ``(events, starts, ends)``."""
    ne_ = 0
    n_start = 0
    for i in range(e0, e1):
        k = e_from[i]
        if not has_in[k]:
            ev_k[ne_] = 1
            ev_key[ne_] = k
            ev_i[ne_] = b_from[i]
            ne_ += 1
            n_start += 1
    n_end = 0
    for i in range(e0, e1):
        k = e_to[i]
        if out_edge[k] < 0 and end_no[k] < 0:
            end_no[k] = n_end
            n_end += 1
            ev_k[ne_] = 2
            ev_key[ne_] = k
            ev_i[ne_] = b_to[i]
            ne_ += 1
    return ne_, n_start, n_end


@nb.njit(cache=True)
def _edge_parameter(corner_pos: np.ndarray, ia: int, ib: int, kpos: np.ndarray, k: int) -> float:
    """Where key ``k`` projects onto the polygon edge from corner ``ia`` to ``ib`` (0 at
    ``ia``, 1 at ``ib``; 0 for a degenerate edge)."""
    a0, a1, a2 = corner_pos[ia, 0], corner_pos[ia, 1], corner_pos[ia, 2]
    b0, b1, b2 = corner_pos[ib, 0], corner_pos[ib, 1], corner_pos[ib, 2]
    d0, d1, d2 = b0 - a0, b1 - a1, b2 - a2
    den = d0 * d0 + d1 * d1 + d2 * d2
    x0, x1, x2 = kpos[k, 0], kpos[k, 1], kpos[k, 2]
    dot = (x0 - a0) * d0 + (x1 - a1) * d1 + (x2 - a2) * d2
    return dot / den if den > 0 else 0.0


@nb.njit(cache=True)
def _place_ends(
    n_ev: int,
    c0: int,
    m: int,
    corner_pos: np.ndarray,
    kpos: np.ndarray,
    ev_i: np.ndarray,
    ev_t: np.ndarray,
    ev_key: np.ndarray,
) -> int:
    """The parameter of the first ``n_ev`` events (chain starts and ends) along their
    polygon edge (corners ``c0:c0 + m``); status 3 for one off the boundary, 4 for one on
    a corner, else 0."""
    for x in range(n_ev):
        bi = ev_i[x]
        if bi < 0:
            return 3
        t = _edge_parameter(corner_pos, c0 + bi, c0 + (bi + 1) % m, kpos, ev_key[x])
        if not 0.0 < t < 1.0:
            return 4
        ev_t[x] = t
    return 0


@nb.njit(cache=True)
def _sort_events(
    n_ev: int,
    ev_i: np.ndarray,
    ev_t: np.ndarray,
    ev_k: np.ndarray,
    ev_key: np.ndarray,
    ev_ord: np.ndarray,
) -> None:
    """``ev_ord[:n_ev]``: the events in :func:`_ev_less` order (insertion sort)."""
    for i in range(n_ev):
        ev_ord[i] = i
    for i in range(1, n_ev):
        x = ev_ord[i]
        j = i - 1
        while j >= 0 and _ev_less(ev_i, ev_t, ev_k, ev_key, x, ev_ord[j]):
            ev_ord[j + 1] = ev_ord[j]
            j -= 1
        ev_ord[j + 1] = x


@nb.njit(cache=True)
def _index_ends(
    n_ev: int,
    ev_k: np.ndarray,
    ev_key: np.ndarray,
    ev_ord: np.ndarray,
    end_no: np.ndarray,
    end_ev: np.ndarray,
) -> bool:
    """Every chain end's position among the sorted events (``end_ev``, by end number);
    False when two ends follow each other on the boundary."""
    for j in range(n_ev):
        x = ev_ord[j]
        if ev_k[x] != 2:
            continue
        end_ev[end_no[ev_key[x]]] = j
        q = (j + 1) % n_ev
        while ev_k[ev_ord[q]] == 0:
            q = (q + 1) % n_ev
        if ev_k[ev_ord[q]] == 2:
            return False
    return True


@nb.njit(cache=True)
def _reset_keys(
    e0: int,
    e1: int,
    e_from: np.ndarray,
    e_to: np.ndarray,
    out_edge: np.ndarray,
    has_in: np.ndarray,
    end_no: np.ndarray,
    seen: np.ndarray,
) -> None:
    """Clear the per-key tables for the points of edges ``e0:e1``."""
    for i in range(e0, e1):
        out_edge[e_from[i]] = -1
        has_in[e_to[i]] = False
        end_no[e_to[i]] = -1
        seen[e_from[i]] = False
        seen[e_to[i]] = False


@nb.njit(cache=True)
def walk(
    corner_off: np.ndarray,
    corner_keys: np.ndarray,
    corner_pos: np.ndarray,
    edge_off: np.ndarray,
    e_from: np.ndarray,
    e_to: np.ndarray,
    b_from: np.ndarray,
    b_to: np.ndarray,
    inside: np.ndarray,
    kpos: np.ndarray,
) -> tuple[Any, ...]:
    """The boundary loops of every region: ``(status, bad, loop_keys, loop_off,
    region_loop_off)``; ``status`` a :data:`WALK_ERRORS` code for region ``bad``.

    Per region: the chain edge leaving each point; the chain starts (points without an
    incoming edge) and ends (without an outgoing one) placed on the polygon boundary by
    their edge and parameter, sorted with the corners; each end continues along the
    boundary (through the corners) to the next start. Loops are walked from every
    unseen chain point in edge order; with no chain end on the boundary and ``inside``,
    the polygon itself is a loop."""
    n_r = corner_off.shape[0] - 1
    ne = e_from.shape[0]
    n_keys = kpos.shape[0]
    loop_keys = np.empty(max(16, 2 * ne + corner_keys.shape[0]), dtype=np.int64)
    loop_off = np.zeros(max(16, ne + n_r + 1), dtype=np.int64)
    region_loop_off = np.zeros(n_r + 1, dtype=np.int64)
    nk = 0
    nl = 0
    # per key (reset after each region): its outgoing chain edge, whether it has an
    # incoming one, its end number, whether the walk has met it
    out_edge = np.full(n_keys, -1, dtype=np.int64)
    has_in = np.zeros(n_keys, dtype=np.bool_)
    end_no = np.full(n_keys, -1, dtype=np.int64)
    seen = np.zeros(n_keys, dtype=np.bool_)
    big_e = 1
    big_c = 1
    for r in range(n_r):
        big_e = max(big_e, edge_off[r + 1] - edge_off[r])
        big_c = max(big_c, corner_off[r + 1] - corner_off[r])
    n_ev = big_c + 2 * big_e
    ev_i = np.empty(n_ev, dtype=np.int64)
    ev_t = np.empty(n_ev)
    ev_k = np.empty(n_ev, dtype=np.int64)
    ev_key = np.empty(n_ev, dtype=np.int64)
    ev_ord = np.empty(n_ev, dtype=np.int64)
    end_ev = np.empty(big_e, dtype=np.int64)
    for r in range(n_r):
        e0 = edge_off[r]
        e1 = edge_off[r + 1]
        c0 = corner_off[r]
        m = corner_off[r + 1] - c0
        if not _link_chains(e0, e1, e_from, e_to, out_edge, has_in):
            return 1, r, loop_keys, loop_off, region_loop_off
        ne_, n_start, n_end = _chain_ends(
            e0, e1, e_from, e_to, b_from, b_to, out_edge, has_in, end_no, ev_i, ev_k, ev_key
        )
        if n_start != n_end:
            return 2, r, loop_keys, loop_off, region_loop_off
        if n_start > 0:
            status = _place_ends(ne_, c0, m, corner_pos, kpos, ev_i, ev_t, ev_key)
            if status != 0:
                return status, r, loop_keys, loop_off, region_loop_off
            for i in range(m):
                ev_i[ne_ + i] = i
                ev_t[ne_ + i] = 0.0
                ev_k[ne_ + i] = 0
                ev_key[ne_ + i] = corner_keys[c0 + i]
            _sort_events(ne_ + m, ev_i, ev_t, ev_k, ev_key, ev_ord)
            if not _index_ends(ne_ + m, ev_k, ev_key, ev_ord, end_no, end_ev):
                return 5, r, loop_keys, loop_off, region_loop_off
            ne_ += m
        for i0 in range(e0, e1):
            k0 = e_from[i0]
            if seen[k0]:
                continue
            k = k0
            guard = 0
            while not seen[k]:
                seen[k] = True
                loop_keys = grow(loop_keys, nk + 1)
                loop_keys[nk] = k
                nk += 1
                if out_edge[k] >= 0:
                    k = e_to[out_edge[k]]
                else:
                    q = (end_ev[end_no[k]] + 1) % ne_
                    while ev_k[ev_ord[q]] == 0:
                        loop_keys = grow(loop_keys, nk + 1)
                        loop_keys[nk] = ev_key[ev_ord[q]]
                        nk += 1
                        q = (q + 1) % ne_
                    k = ev_key[ev_ord[q]]
                guard += 1
                if guard > 1_000_000:
                    return 6, r, loop_keys, loop_off, region_loop_off
            if k != k0:
                return 7, r, loop_keys, loop_off, region_loop_off
            loop_off = grow(loop_off, nl + 2)
            nl += 1
            loop_off[nl] = nk
        if n_start == 0 and inside[r]:
            loop_keys = grow(loop_keys, nk + m)
            loop_keys[nk : nk + m] = corner_keys[c0 : c0 + m]
            nk += m
            loop_off = grow(loop_off, nl + 2)
            nl += 1
            loop_off[nl] = nk
        region_loop_off[r + 1] = nl
        _reset_keys(e0, e1, e_from, e_to, out_edge, has_in, end_no, seen)
    return 0, -1, loop_keys[:nk], loop_off[: nl + 1], region_loop_off


@nb.njit(cache=True)
def _emit_rows(
    tri: np.ndarray,
    i0: int,
    i1: int,
    second: int,
    third: int,
    lab_r: int,
    code_r: int,
    mesh_r: bool,
    lab: np.ndarray,
    code: np.ndarray,
    key: np.ndarray,
    mesh: np.ndarray,
    q: int,
) -> int:
    """Write triangles ``tri[i0:i1]`` (corners 0, ``second``, ``third``: 1, 2 as they
    are, 2, 1 reversed) labelled ``lab_r``/``code_r``/``mesh_r`` from row ``q`` on; the
    next free row."""
    for i in range(i0, i1):
        lab[q] = lab_r
        code[q] = code_r
        key[q, 0] = tri[i, 0]
        key[q, 1] = tri[i, second]
        key[q, 2] = tri[i, third]
        mesh[q] = mesh_r
        q += 1
    return q


@nb.njit(cache=True)
def emit(
    tri: np.ndarray,
    tri_off: np.ndarray,
    lab1: np.ndarray,
    code1: np.ndarray,
    lab2: np.ndarray,
    code2: np.ndarray,
    surface: np.ndarray,
) -> tuple[Any, ...]:
    """The soup triangles of every region: its triangles labelled ``lab1``/``code1``,
    and (when ``lab2 > -2``) reversed for ``lab2``/``code2``; ``surface`` marks mesh
    surface regions. Returns ``(lab, code, key, from_mesh)``."""
    n_r = lab1.shape[0]
    total = 0
    for r in range(n_r):
        cnt = tri_off[r + 1] - tri_off[r]
        total += cnt if lab2[r] < -1 else 2 * cnt
    lab = np.empty(total, dtype=np.int64)
    code = np.empty(total, dtype=np.int64)
    key = np.empty((total, 3), dtype=np.int64)
    mesh = np.empty(total, dtype=np.bool_)
    q = 0
    for r in range(n_r):
        i0, i1 = tri_off[r], tri_off[r + 1]
        q = _emit_rows(tri, i0, i1, 1, 2, lab1[r], code1[r], surface[r], lab, code, key, mesh, q)
        if lab2[r] >= -1:
            q = _emit_rows(
                tri, i0, i1, 2, 1, lab2[r], code2[r], surface[r], lab, code, key, mesh, q
            )
    return lab, code, key, mesh
