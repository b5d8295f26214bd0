"""Numba kernel: closedness check and edge-connected components of a labelled soup."""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np

from cleave.engine.output._dedupe_kernel import dedupe


@nb.njit(cache=True)
def find_root(parent: np.ndarray, i: int) -> int:
    """The root of ``i`` in the union-find forest ``parent`` (paths halved on the way)."""
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@nb.njit(cache=True)
def union_lower(parent: np.ndarray, a: int, b: int) -> None:
    """Join the trees of ``a`` and ``b`` in ``parent``; the lower root stays the root."""
    ra = find_root(parent, a)
    rb = find_root(parent, b)
    if ra < rb:
        parent[rb] = ra
    elif rb < ra:
        parent[ra] = rb


@nb.njit(cache=True, nogil=True)
def _checked_half_edges(
    tk: np.ndarray, check: np.ndarray, n_keys: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(start, he_to, he_tri)``: the half-edges with ``check[t, k]`` grouped by their
    first key (row order within a group): each one's other key and triangle, and the
    group starts (``n_keys + 1``)."""
    n = tk.shape[0]
    start = np.zeros(n_keys + 1, dtype=np.int64)
    m = 0
    for t in range(n):
        for k in range(3):
            if check[t, k]:
                start[tk[t, k] + 1] += 1
                m += 1
    for v in range(n_keys):
        start[v + 1] += start[v]
    fill = start[:-1].copy()
    he_to = np.empty(m, dtype=np.int64)
    he_tri = np.empty(m, dtype=np.int64)
    for t in range(n):
        for k in range(3):
            if check[t, k]:
                a = tk[t, k]
                j = fill[a]
                fill[a] += 1
                he_to[j] = tk[t, (k + 1) % 3]
                he_tri[j] = t
    return start, he_to, he_tri


@nb.njit(cache=True, nogil=True)
def _join_twins(
    start: np.ndarray, he_to: np.ndarray, he_tri: np.ndarray, lab: np.ndarray, parent: np.ndarray
) -> int:
    """Match every half-edge with its twin (the one reverse half-edge of its label) and
    join their triangles in ``parent``: status 0, 1 for an edge used twice, 2 for an edge
    without its twin. Each one is matched once, from whichever side comes first."""
    mate = np.full(he_to.shape[0], -1, dtype=np.int64)
    for a in range(start.shape[0] - 1):
        for j in range(start[a], start[a + 1]):
            if mate[j] >= 0:
                continue
            b = he_to[j]
            t = he_tri[j]
            lt = lab[t]
            twin = -1
            for jj in range(start[b], start[b + 1]):
                if he_to[jj] == a and lab[he_tri[jj]] == lt:
                    if twin >= 0:
                        return 1
                    twin = jj
            if twin < 0:
                return 2
            if mate[twin] >= 0:
                return 1
            mate[j] = twin
            mate[twin] = j
            found = he_tri[twin]
            union_lower(parent, t, found)
    return 0


@nb.njit(cache=True, nogil=True)
def _number_roots(parent: np.ndarray, comp: np.ndarray) -> int:
    """``comp``: every row's tree in ``parent``, numbered in order of first appearance;
    how many there are."""
    n = comp.shape[0]
    ids = np.full(n, -1, dtype=np.int64)
    count = 0
    for t in range(n):
        r = find_root(parent, t)
        if ids[r] < 0:
            ids[r] = count
            count += 1
        comp[t] = ids[r]
    return count


@nb.njit(cache=True, nogil=True)
def components_masked(
    tk: np.ndarray, lab: np.ndarray, n_keys: int, check: np.ndarray, joined: np.ndarray
) -> Any:
    """``(status, comp, count)``: status 0 when every checked directed edge of every
    label occurs once and its reverse once (closed, consistently oriented,
    edge-manifold), 1 for an edge used twice, 2 for an edge without its twin; ``comp``
    numbers the edge-connected components of the triangles in order of first
    appearance. Only the half-edges with ``check[t, k]`` (edge
    ``tk[t, k] -> tk[t, (k + 1) % 3]``) are matched with their twins, among themselves,
    and the row pairs ``joined`` are known to share a closed edge (they are joined
    without a check)."""
    n = tk.shape[0]
    start, he_to, he_tri = _checked_half_edges(tk, check, n_keys)
    parent = np.arange(n)
    comp = np.empty(n, dtype=np.int64)
    for i in range(joined.shape[0]):
        union_lower(parent, joined[i, 0], joined[i, 1])
    status = _join_twins(start, he_to, he_tri, lab, parent)
    if status != 0:
        return status, comp, 0
    return 0, comp, _number_roots(parent, comp)


@nb.njit(cache=True)
def split(
    tk: np.ndarray,
    comp: np.ndarray,
    count: int,
    kpos: np.ndarray,
    centre: np.ndarray,
    fid: np.ndarray,
    from_mesh: np.ndarray,
) -> Any:
    """Group the triangles by component (stable), renumber each component's keys in
    order of first use, and gather each one's vertices. Returns ``(order, dest, tstart,
    local, fid, from_mesh, vpos, vstart, volume, mean, box)``: the soup row of every
    grouped row and the grouped row of every soup row, group starts, local triangles
    (int32, as the fragments' meshes keep them), the rows' ``fid`` and ``from_mesh`` in
    group order, vertex positions and starts; per component its signed volume (about
    ``centre``), vertex mean and box ``(2, 3)``."""
    n = tk.shape[0]
    n_keys = kpos.shape[0]
    tstart = np.zeros(count + 1, dtype=np.int64)
    for t in range(n):
        tstart[comp[t] + 1] += 1
    for c in range(count):
        tstart[c + 1] += tstart[c]
    fill = tstart[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    dest = np.empty(n, dtype=np.int64)
    fid_s = np.empty(n, dtype=np.int64)
    fm_s = np.empty(n, dtype=np.bool_)
    for t in range(n):
        j = fill[comp[t]]
        order[j] = t
        dest[t] = j
        fid_s[j] = fid[t]
        fm_s[j] = from_mesh[t]
        fill[comp[t]] += 1
    mark = np.full(n_keys, -1, dtype=np.int64)
    lid = np.empty(n_keys, dtype=np.int64)
    local = np.empty((n, 3), dtype=np.int32)
    vpos = np.empty((3 * n, 3))
    vstart = np.zeros(count + 1, dtype=np.int64)
    volume = np.zeros(count)
    mean = np.zeros((count, 3))
    box = np.empty((count, 2, 3))
    c0, c1, c2 = centre[0], centre[1], centre[2]
    nv = 0
    for c in range(count):
        base = nv
        s0 = s1 = s2 = 0.0
        lo0 = lo1 = lo2 = np.inf
        hi0 = hi1 = hi2 = -np.inf
        acc = 0.0
        for j in range(tstart[c], tstart[c + 1]):
            t = order[j]
            for k in range(3):
                key = tk[t, k]
                if mark[key] != c:
                    mark[key] = c
                    lid[key] = nv - base
                    x, y, z = kpos[key, 0], kpos[key, 1], kpos[key, 2]
                    vpos[nv, 0] = x
                    vpos[nv, 1] = y
                    vpos[nv, 2] = z
                    s0 += x
                    s1 += y
                    s2 += z
                    lo0, lo1, lo2 = min(lo0, x), min(lo1, y), min(lo2, z)
                    hi0, hi1, hi2 = max(hi0, x), max(hi1, y), max(hi2, z)
                    nv += 1
                local[j, k] = lid[key]
            i0, i1, i2 = tk[t, 0], tk[t, 1], tk[t, 2]
            x0, y0, z0 = kpos[i0, 0] - c0, kpos[i0, 1] - c1, kpos[i0, 2] - c2
            x1, y1, z1 = kpos[i1, 0] - c0, kpos[i1, 1] - c1, kpos[i1, 2] - c2
            x2, y2, z2 = kpos[i2, 0] - c0, kpos[i2, 1] - c1, kpos[i2, 2] - c2
            acc += x0 * (y1 * z2 - z1 * y2) + y0 * (z1 * x2 - x1 * z2) + z0 * (x1 * y2 - y1 * x2)
        vstart[c + 1] = nv
        volume[c] = acc / 6.0
        m = max(nv - base, 1)
        mean[c, 0], mean[c, 1], mean[c, 2] = s0 / m, s1 / m, s2 / m
        box[c, 0, 0], box[c, 0, 1], box[c, 0, 2] = lo0, lo1, lo2
        box[c, 1, 0], box[c, 1, 1], box[c, 1, 2] = hi0, hi1, hi2
    return order, dest, tstart, local, fid_s, fm_s, vpos[:nv], vstart, volume, mean, box


@nb.njit(cache=True, nogil=True)
def known_edges(
    tk: np.ndarray,
    fid: np.ndarray,
    from_mesh: np.ndarray,
    lab: np.ndarray,
    stri: np.ndarray,
    adj: np.ndarray,
    n_keys: int,
) -> Any:
    """``(whole, nbr, start, hid)``: the rows that are a source triangle unchanged (its
    vertices in its own order; mesh vertex ``v`` has key ``v``; each source triangle at
    most once, else none is); ``nbr[t, k]``, the row across half-edge ``k`` of row ``t``
    (edge ``tk[t, k] -> tk[t, (k + 1) % 3]``) when both rows are whole, neighbours in the
    source and of one label (``adj``: :meth:`Source.edge_adjacency`; the source is a
    closed oriented 2-manifold, so that edge is matched already), else -1; the half-edges
    still to be matched, ``hid`` (``3 * t + k``, in row order), and ``start``, how many of
    them have each lower key (prefix sums: ``start[v]`` of lower keys ``< v``). With an
    ``adj`` of another length than ``stri`` no edge is known."""
    n = tk.shape[0]
    n_src = stri.shape[0]
    whole = np.zeros(n, dtype=np.bool_)
    row_of = np.full(n_src, -1, dtype=np.int32)
    known = adj.shape[0] == n_src
    for r in range(n):
        if from_mesh[r]:
            s = fid[r]
            if tk[r, 0] == stri[s, 0] and tk[r, 1] == stri[s, 1] and tk[r, 2] == stri[s, 2]:
                if row_of[s] >= 0:  # a source triangle twice: trust no row
                    whole[:] = False
                    known = False
                    break
                whole[r] = True
                row_of[s] = r
    nbr = np.empty((n, 3), dtype=np.int32)
    start = np.zeros(n_keys + 1, dtype=np.int32)
    hid = np.empty(3 * n, dtype=np.int32)
    m = 0
    for r in range(n):
        if known and whole[r]:
            s = fid[r]
            lr = lab[r]
            for k in range(3):
                rr = row_of[adj[s, k]]
                if rr >= 0 and lab[rr] == lr:
                    nbr[r, k] = rr
                else:
                    nbr[r, k] = -1
                    start[min(tk[r, k], tk[r, (k + 1) % 3]) + 1] += 1
                    hid[m] = 3 * r + k
                    m += 1
        else:
            a, b, c = tk[r, 0], tk[r, 1], tk[r, 2]
            nbr[r, 0] = nbr[r, 1] = nbr[r, 2] = -1
            start[min(a, b) + 1] += 1
            start[min(b, c) + 1] += 1
            start[min(c, a) + 1] += 1
            hid[m] = 3 * r
            hid[m + 1] = 3 * r + 1
            hid[m + 2] = 3 * r + 2
            m += 3
    for v in range(n_keys):
        start[v + 1] += start[v]
    return whole, nbr, start, hid[:m]


@nb.njit(cache=True, nogil=True)
def _by_lower_key(
    tk: np.ndarray, lab: np.ndarray, start: np.ndarray, hid: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The half-edges ``hid`` grouped by lower key (``start``: the groups' prefix sums),
    as ``(upper key, label, 2 * hid + (a < b))`` for edge ``a -> b``."""
    m = hid.shape[0]
    fill = start[:-1].copy()
    ehi = np.empty(m, dtype=np.int32)
    elab = np.empty(m, dtype=np.int64)
    eh = np.empty(m, dtype=np.int64)
    for i in range(m):
        h = hid[i]
        t = h // 3
        k = h - 3 * t
        a = tk[t, k]
        b = tk[t, (k + 1) % 3]
        lo = min(a, b)
        j = fill[lo]
        fill[lo] = j + 1
        ehi[j] = max(a, b)
        elab[j] = lab[t]
        eh[j] = 2 * h + (a < b)
    return ehi, elab, eh


@nb.njit(cache=True, nogil=True)
def _pair_by_lower_key(
    start: np.ndarray, ehi: np.ndarray, elab: np.ndarray, eh: np.ndarray, nbr: np.ndarray
) -> tuple[bool, int]:
    """Pair the half-edges grouped by :func:`_by_lower_key` by upper key and label (a
    table indexed by key, reset after each group), entering each pair's rows in ``nbr``:
    ``(ok, pairs)``; not ok at a third one, the same direction twice, or a self-loop."""
    n_keys = start.shape[0] - 1
    m = ehi.shape[0]
    head = np.full(n_keys, -1, dtype=np.int32)
    nxt = np.empty(m, dtype=np.int32)
    paired = np.zeros(m, dtype=np.bool_)
    npair = 0
    for lo in range(n_keys):
        e0 = start[lo]
        e1 = start[lo + 1]
        for e in range(e0, e1):
            hi = ehi[e]
            le = elab[e]
            f = head[hi]
            while f >= 0 and elab[f] != le:
                f = nxt[f]
            if f < 0:  # the first of its edge and label in this group
                nxt[e] = head[hi]
                head[hi] = e
                continue
            if paired[f] or (eh[f] & 1) == (eh[e] & 1) or hi == lo:
                return False, npair
            paired[f] = True
            paired[e] = True
            npair += 1
            hf = eh[f] >> 1
            he = eh[e] >> 1
            tf = hf // 3
            te = he // 3
            nbr[te, he - 3 * te] = tf
            nbr[tf, hf - 3 * tf] = te
        for e in range(e0, e1):
            head[ehi[e]] = -1
    return True, npair


@nb.njit(cache=True, nogil=True)
def _masked_fallback(
    tk: np.ndarray, lab: np.ndarray, n_keys: int, nbr: np.ndarray, hid: np.ndarray
) -> Any:
    """:func:`components_masked` checking the half-edges ``hid``, with the rows ``nbr``
    knows across the others joined."""
    n = tk.shape[0]
    m = hid.shape[0]
    check = np.zeros((n, 3), dtype=np.bool_)
    for i in range(m):
        check[hid[i] // 3, hid[i] % 3] = True
    joined = np.empty((3 * n, 2), dtype=np.int64)
    nj = 0
    for t in range(n):
        for k in range(3):
            if not check[t, k] and nbr[t, k] > t:
                joined[nj, 0] = t
                joined[nj, 1] = nbr[t, k]
                nj += 1
    return components_masked(tk, lab, n_keys, check, joined[:nj])


@nb.njit(cache=True, nogil=True)
def _flood_components(nbr: np.ndarray) -> tuple[np.ndarray, int]:
    """``(comp, count)``: the components of the rows joined by ``nbr`` (every half-edge
    has its row across), flood-filled from the rows in order."""
    n = nbr.shape[0]
    comp = np.full(n, -1, dtype=np.int64)
    stack = np.empty(n, dtype=np.int32)
    count = 0
    for t in range(n):
        if comp[t] >= 0:
            continue
        comp[t] = count
        stack[0] = t
        sp = 1
        while sp > 0:
            sp -= 1
            u = stack[sp]
            for k in range(3):
                v = nbr[u, k]
                if comp[v] < 0:
                    comp[v] = count
                    stack[sp] = v
                    sp += 1
        count += 1
    return comp, count


@nb.njit(cache=True, nogil=True)
def soup_components(
    tk: np.ndarray,
    fid: np.ndarray,
    from_mesh: np.ndarray,
    lab: np.ndarray,
    stri: np.ndarray,
    adj: np.ndarray,
    n_keys: int,
) -> Any:
    """``(status, comp, count, whole)`` of a labelled soup: :func:`components_masked` of
    the half-edges :func:`known_edges` leaves unmatched (with the edges it knows joined),
    and ``whole``; the same status and components, faster. The unmatched half-edges are
    grouped by lower key and paired by upper key and label (a table indexed by key, reset
    after each group); the components are flood-filled from the rows in order. Anything
    but exactly one reverse twin per half-edge (an error, or a self-loop edge) defers to
    :func:`components_masked` itself, for its exact status."""
    whole, nbr, start, hid = known_edges(tk, fid, from_mesh, lab, stri, adj, n_keys)
    ehi, elab, eh = _by_lower_key(tk, lab, start, hid)
    ok, npair = _pair_by_lower_key(start, ehi, elab, eh, nbr)
    if not ok or 2 * npair != hid.shape[0]:
        status, comp, count = _masked_fallback(tk, lab, n_keys, nbr, hid)
        return status, comp, count, whole
    comp, count = _flood_components(nbr)
    return 0, comp, count, whole


@nb.njit(cache=True)
def _weld(
    bits: np.ndarray, tri: np.ndarray, n_a: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(first, wt, in_a, in_b)``: the first stacked vertex of every welded vertex (bit-
    identical positions ``bits``), the triangles on welded vertices, and which welded
    vertices piece ``a`` (the first ``n_a`` triangles) and piece ``b`` use."""
    nt = tri.shape[0]
    first, wid = dedupe(np.zeros(bits.shape[0], dtype=np.int64), bits)
    nw = first.shape[0]
    in_a = np.zeros(nw, dtype=np.bool_)
    in_b = np.zeros(nw, dtype=np.bool_)
    wt = np.empty((nt, 3), dtype=np.int64)
    for t in range(nt):
        for k in range(3):
            w = wid[tri[t, k]]
            wt[t, k] = w
            if t < n_a:
                in_a[w] = True
            else:
                in_b[w] = True
    return first, wt, in_a, in_b


@nb.njit(cache=True)
def _cancel_opposite(wt: np.ndarray, n_a: int, in_b: np.ndarray) -> tuple[bool, np.ndarray]:
    """``(dropped, keep)``: each triangle of ``a`` (the first ``n_a``) cancels with a kept
    one of ``b`` on the same three vertices in the opposite orientation (``b``'s, the small
    piece's, in a hash table by sorted vertex triple); whether any did, and the rest."""
    nt = wt.shape[0]
    keep = np.ones(nt, dtype=np.bool_)
    dropped = False
    n_b = nt - n_a
    bsize = 1
    while bsize < 2 * n_b + 2:
        bsize *= 2
    btab = np.full(bsize, -1, dtype=np.int64)
    bnext = np.full(nt, -1, dtype=np.int64)
    for t in range(n_a, nt):
        s0, s1, s2 = _sorted3(wt[t, 0], wt[t, 1], wt[t, 2])
        b_slot = _slot3(s0, s1, s2, bsize)
        bnext[t] = btab[b_slot]
        btab[b_slot] = t
    for t in range(n_a):
        w0, w1, w2 = wt[t, 0], wt[t, 1], wt[t, 2]
        if not (in_b[w0] and in_b[w1] and in_b[w2]):
            continue
        s0, s1, s2 = _sorted3(w0, w1, w2)
        even = _even(w0, w1, w2, s0)
        u = btab[_slot3(s0, s1, s2, bsize)]
        while u >= 0:
            if keep[u]:
                x0, x1, x2 = _sorted3(wt[u, 0], wt[u, 1], wt[u, 2])
                if (
                    x0 == s0
                    and x1 == s1
                    and x2 == s2
                    and _even(wt[u, 0], wt[u, 1], wt[u, 2], x0) != even
                ):
                    keep[t] = False
                    keep[u] = False
                    dropped = True
                    break
            u = bnext[u]
    return dropped, keep


@nb.njit(cache=True)
def _kept(
    wt: np.ndarray, keep: np.ndarray, in_a: np.ndarray, in_b: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(fused, check)``: the kept triangles, and which of their edges join two vertices
    both pieces use (the ones to match again)."""
    nt = wt.shape[0]
    nk = 0
    for t in range(nt):
        if keep[t]:
            nk += 1
    fused = np.empty((nk, 3), dtype=np.int64)
    check = np.zeros((nk, 3), dtype=np.bool_)
    r = 0
    for t in range(nt):
        if keep[t]:
            for k in range(3):
                fused[r, k] = wt[t, k]
            for k in range(3):
                p, q = wt[t, k], wt[t, (k + 1) % 3]
                check[r, k] = in_a[p] and in_b[p] and in_a[q] and in_b[q]
            r += 1
    return fused, check


@nb.njit(cache=True)
def _used_vertices(fused: np.ndarray, first: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(rep, local)``: the stacked vertex standing for each welded vertex ``fused``
    uses, in ascending welded ID (``a``'s vertices first, in their order), and ``fused``
    indexing them."""
    nk = fused.shape[0]
    nw = first.shape[0]
    lid = np.full(nw, -1, dtype=np.int64)
    rep = np.empty(nw, dtype=np.int64)
    nl = 0
    used = np.zeros(nw, dtype=np.bool_)
    for i in range(nk):
        for k in range(3):
            used[fused[i, k]] = True
    for w in range(nw):
        if used[w]:
            lid[w] = nl
            rep[nl] = first[w]
            nl += 1
    local = np.empty((nk, 3), dtype=np.int64)
    for i in range(nk):
        for k in range(3):
            local[i, k] = lid[fused[i, k]]
    return rep[:nl], local


@nb.njit(cache=True)
def fuse(bits: np.ndarray, tri: np.ndarray, n_a: int) -> Any:
    """Two touching closed pieces stacked: ``bits`` the uint32 view of their vertex
    positions, ``tri`` their triangles (the first ``n_a`` rows are piece ``a``'s, indexing
    the stacked vertices). Vertices with bit-identical positions are welded; a triangle of
    ``b`` and one of ``a`` on the same three welded vertices in opposite orientations
    cancel. Returns ``(fused, keep, rep, local)``: whether anything cancelled and the rest
    is closed; which stacked triangles are kept; the stacked vertex standing for each
    vertex of the fused piece (in order of first appearance); and the kept triangles
    indexing them."""
    first, wt, in_a, in_b = _weld(bits, tri, n_a)
    dropped, keep = _cancel_opposite(wt, n_a, in_b)
    empty = np.zeros(0, dtype=np.int64)
    if not dropped:
        return False, keep, empty, np.zeros((0, 3), dtype=np.int64)
    fused, check = _kept(wt, keep, in_a, in_b)
    nk = fused.shape[0]
    nw = first.shape[0]
    status, _, _ = components_masked(
        fused, np.zeros(nk, dtype=np.int64), nw, check, np.zeros((0, 2), dtype=np.int64)
    )
    if status != 0:
        return False, keep, empty, np.zeros((0, 3), dtype=np.int64)
    rep, local = _used_vertices(fused, first)
    return True, keep, rep, local


@nb.njit(cache=True, inline="always")
def _sorted3(a: int, b: int, c: int) -> tuple[int, int, int]:
    if a > b:
        a, b = b, a
    if b > c:
        b, c = c, b
    if a > b:
        a, b = b, a
    return a, b, c


@nb.njit(cache=True, inline="always")
def _even(w0: int, w1: int, w2: int, lowest: int) -> bool:
    """Whether (w0, w1, w2) is a cyclic rotation of its sorted order."""
    if w0 == lowest:
        return w1 < w2
    if w1 == lowest:
        return w2 < w0
    return w0 < w1


@nb.njit(cache=True, inline="always")
def _slot3(a: int, b: int, c: int, size: int) -> int:
    h = np.uint64(a) * np.uint64(0x9E3779B97F4A7C15)
    h = (h ^ np.uint64(b)) * np.uint64(0x100000001B3)
    h = (h ^ np.uint64(c)) * np.uint64(0x100000001B3)
    return int(h & np.uint64(size - 1))


@nb.njit(cache=True)
def touching(q: np.ndarray, pts: np.ndarray, lo: np.ndarray, hi: np.ndarray, tol: float) -> int:
    """How many points of ``q`` inside the box ``[lo, hi]`` lie within ``tol`` of a point
    of ``pts`` (a small piece's vertices: brute force)."""
    t2 = tol * tol
    count = 0
    for r in range(q.shape[0]):
        x, y, z = q[r, 0], q[r, 1], q[r, 2]
        if x < lo[0] or y < lo[1] or z < lo[2] or x > hi[0] or y > hi[1] or z > hi[2]:
            continue
        for s in range(pts.shape[0]):
            dx, dy, dz = x - pts[s, 0], y - pts[s, 1], z - pts[s, 2]
            if dx * dx + dy * dy + dz * dz <= t2:
                count += 1
                break
    return count
