"""Closedness and edge-connected components of a labelled triangle soup: the fast kernel
against the plain matching of every half-edge (``components_masked``)."""

from __future__ import annotations

import numpy as np
import pytest

from cleave.engine.islands._islands_kernel import components_masked, soup_components
from cleave.engine.source.surface import _edge_pairs

# a cube: 8 corners, 12 outward triangles (closed, oriented)
_CUBE = np.array(
    [
        [0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
        [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7],
    ],
    dtype=np.int64,
)  # fmt: skip


def _adjacency(stri: np.ndarray) -> np.ndarray:
    pairs = _edge_pairs(stri, int(stri.max()) + 1)
    if pairs is None:
        return np.zeros((0, 3), dtype=np.int32)
    adj = np.full((len(stri), 3), -1, dtype=np.int32)
    adj[pairs[:, 0], pairs[:, 1]] = pairs[:, 2]
    adj[pairs[:, 2], pairs[:, 3]] = pairs[:, 0]
    return adj


def _reference(
    tk: np.ndarray,
    fid: np.ndarray,
    from_mesh: np.ndarray,
    lab: np.ndarray,
    stri: np.ndarray,
    n_keys: int,
) -> tuple[int, np.ndarray, int, np.ndarray]:
    """The original formulation: whole rows, their same-label source pairs joined without
    a check, every other half-edge matched by ``components_masked``."""
    n = len(tk)
    whole = np.zeros(n, dtype=bool)
    row_of = np.full(len(stri), -1)
    dup = False
    for r in range(n):
        if from_mesh[r] and np.array_equal(tk[r], stri[fid[r]]):
            dup |= bool(row_of[fid[r]] >= 0)
            whole[r] = True
            row_of[fid[r]] = r
    check = np.ones((n, 3), dtype=bool)
    joined = []
    pairs = _edge_pairs(stri, int(stri.max()) + 1)
    if dup:
        whole[:] = False
    elif pairs is not None:
        for t, k, u, j in pairs:
            ra, rb = row_of[t], row_of[u]
            if ra >= 0 and rb >= 0 and lab[ra] == lab[rb]:
                check[ra, k] = check[rb, j] = False
                joined.append((ra, rb))
    status, comp, count = components_masked(
        tk, lab, n_keys, check, np.array(joined, dtype=np.int64).reshape(-1, 2)
    )
    return int(status), comp, int(count), whole


def _run(
    tk: np.ndarray, fid: np.ndarray, from_mesh: np.ndarray, lab: np.ndarray, stri: np.ndarray
) -> tuple[int, np.ndarray, int, np.ndarray]:
    n_keys = int(max(tk.max(), stri.max())) + 1
    tk = np.ascontiguousarray(tk, dtype=np.int64)
    lab = np.ascontiguousarray(lab, dtype=np.int64)
    fid = np.ascontiguousarray(fid, dtype=np.int64)
    got = soup_components(tk, fid, from_mesh, lab, stri, _adjacency(stri), n_keys)
    ref = _reference(tk, fid, from_mesh, lab, stri, n_keys)
    assert int(got[0]) == ref[0]
    assert np.array_equal(got[3], ref[3])  # whole
    if ref[0] == 0:
        assert int(got[2]) == ref[2] and np.array_equal(got[1], ref[1])
    return int(got[0]), got[1], int(got[2]), got[3]


def _two_cubes() -> tuple[np.ndarray, np.ndarray]:
    """A source of two disjoint cubes (24 triangles) and its cut soup: source triangle 0
    split at a new key (its centre) into three rows."""
    stri = np.vstack([_CUBE, _CUBE + 8])
    a, b, c = stri[0]
    centre = 16
    rows = [stri[i] for i in range(1, 24)] + [[a, b, centre], [b, c, centre], [c, a, centre]]
    return stri, np.array(rows, dtype=np.int64)


def test_two_closed_cubes_are_two_components_in_order_of_first_row() -> None:
    stri, tk = _two_cubes()
    fid = np.r_[np.arange(1, 24), 0, 0, 0]
    from_mesh = np.ones(len(tk), dtype=bool)
    lab = np.where(fid < 12, 5, 3)
    # rows of the second cube first: it is component 0
    order = np.r_[np.arange(11, 23), np.arange(11), 23, 24, 25]
    status, comp, count, whole = _run(tk[order], fid[order], from_mesh, lab[order], stri)
    assert status == 0 and count == 2
    assert np.array_equal(comp, np.r_[np.zeros(12), np.ones(14)])
    assert np.array_equal(whole, np.r_[np.ones(23, dtype=bool), np.zeros(3, dtype=bool)])


def test_a_label_boundary_splits_a_closed_cube_only_where_closed() -> None:
    stri = _CUBE.copy()
    tk = stri.copy()
    fid = np.arange(12)
    from_mesh = np.ones(12, dtype=bool)
    # one cube, two labels: each label's part is open (its edges to the other part)
    status, *_ = _run(tk, fid, from_mesh, np.r_[np.zeros(6), np.ones(6)].astype(np.int64), stri)
    assert status == 2
    status, comp, count, _ = _run(tk, fid, from_mesh, np.zeros(12, dtype=np.int64), stri)
    assert status == 0 and count == 1 and not comp.any()


def test_an_edge_used_twice_is_status_1_and_a_missing_twin_status_2() -> None:
    stri, tk = _two_cubes()
    fid = np.r_[np.arange(1, 24), 0, 0, 0]
    from_mesh = np.ones(len(tk), dtype=bool)
    lab = np.zeros(len(tk), dtype=np.int64)
    # one label over both cubes: still closed, two components
    status, _, count, _ = _run(tk, fid, from_mesh, lab, stri)
    assert status == 0 and count == 2
    # the second cube moved onto the first along an edge (keys shared): each of the
    # shared cube edge's half-edges is used twice in one direction
    glued = tk.copy()
    second = glued[11:23]
    second[second == 8 + 2] = 1  # corners 2, 6 of cube two are corners 1, 5 of cube one
    second[second == 8 + 6] = 5
    stri2 = stri.copy()
    stri2[stri2 == 10] = 1
    stri2[stri2 == 14] = 5
    status, *_ = _run(glued, fid, from_mesh, lab, stri2)
    assert status == 1
    # a row dropped: its three edges have no twin
    status, *_ = _run(tk[1:], fid[1:], from_mesh[1:], lab[1:], stri)
    assert status == 2
    # the same row twice (cut rows, not whole): an edge used twice
    status, *_ = _run(
        np.vstack([tk, tk[-1:]]), np.r_[fid, 0], np.r_[from_mesh, True], np.r_[lab, 0], stri
    )
    assert status == 1
    # a whole row twice: no row is trusted as whole, every edge is matched
    status, _, _, whole = _run(
        np.vstack([tk, tk[:1]]), np.r_[fid, fid[0]], np.r_[from_mesh, True], np.r_[lab, 0], stri
    )
    assert status == 1 and not whole.any()


def test_a_non_manifold_source_matches_every_edge() -> None:
    # a source with an edge of four triangles (two cubes sharing an edge): no adjacency
    stri = np.vstack([_CUBE, _CUBE + 8])
    stri[stri == 10] = 1
    stri[stri == 14] = 5
    assert _adjacency(stri).shape == (0, 3)
    fid = np.arange(24)
    from_mesh = np.ones(24, dtype=bool)
    lab = np.r_[np.zeros(12), np.ones(12)].astype(np.int64)
    status, comp, count, whole = _run(stri.copy(), fid, from_mesh, lab, stri)
    assert status == 0 and count == 2 and whole.all()
    assert np.array_equal(comp, lab)
    status, *_ = _run(stri.copy(), fid, from_mesh, np.zeros(24, dtype=np.int64), stri)
    assert status == 1


@pytest.mark.parametrize("seed", range(40))
def test_random_soups_match_the_plain_matching(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n_cubes = int(rng.integers(1, 5))
    stri = np.vstack([_CUBE + 8 * i for i in range(n_cubes)])
    n_src = len(stri)
    labels = rng.integers(0, 3, n_cubes)  # one label per cube: closed pieces
    rows, fid, lab = [], [], []
    next_key = 8 * n_cubes
    for s in range(n_src):
        a, b, c = (int(x) for x in stri[s])
        if rng.random() < 0.3:  # cut at a new key: three rows
            for p, q in ((a, b), (b, c), (c, a)):
                rows.append([p, q, next_key])
                fid.append(s)
                lab.append(labels[s // 12])
            next_key += 1
        else:
            rot = int(rng.integers(0, 3)) if rng.random() < 0.2 else 0  # rotated: not whole
            rows.append([[a, b, c], [b, c, a], [c, a, b]][rot])
            fid.append(s)
            lab.append(labels[s // 12])
    tk = np.array(rows, dtype=np.int64)
    fid_a = np.array(fid, dtype=np.int64)
    lab_a = np.array(lab, dtype=np.int64)
    from_mesh = rng.random(len(tk)) < 0.9
    mode = seed % 4
    if mode == 1:  # relabel some rows: open pieces
        i = rng.integers(0, len(tk), 2)
        lab_a[i] = 7
    elif mode == 2:  # flip a row: its edges run the wrong way
        i = int(rng.integers(0, len(tk)))
        tk[i] = tk[i, ::-1]
    elif mode == 3:  # duplicate a row
        i = int(rng.integers(0, len(tk)))
        tk, fid_a = np.vstack([tk, tk[i : i + 1]]), np.r_[fid_a, fid_a[i]]
        lab_a, from_mesh = np.r_[lab_a, lab_a[i]], np.r_[from_mesh, from_mesh[i]]
    order = rng.permutation(len(tk))
    status, _, count, _ = _run(tk[order], fid_a[order], from_mesh[order], lab_a[order], stri)
    if mode == 0:
        assert status == 0 and count == n_cubes
    else:
        assert status != 0
