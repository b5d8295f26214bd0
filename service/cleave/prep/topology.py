"""Topology of an indexed triangle mesh: edges, sheets, boundary loops, orientation.

All functions are vectorised over numpy arrays; ``triangles`` is (T, 3) int indices into
a welded vertex array. An *edge* is an unordered vertex pair; a *manifold edge* is used by
exactly two triangles; a *sheet* is a maximal set of triangles connected across manifold
edges (non-manifold edges and boundary edges separate sheets).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import breadth_first_order, connected_components

IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class EdgeTable:
    """Every half-edge of a mesh grouped by its undirected edge.

    ``edges`` (E, 2) sorted vertex pairs; ``counts`` (E,) triangles per edge;
    ``half_edge`` (3T,) the edge of each half-edge (triangle t, corner k at 3t+k, going
    from corner k to corner k+1).
    """

    edges: IntArray
    counts: IntArray
    half_edge: IntArray

    @property
    def boundary(self) -> NDArray[np.bool_]:
        """Mask of edges used by one triangle."""
        return np.asarray(self.counts == 1, dtype=np.bool_)

    @property
    def non_manifold(self) -> NDArray[np.bool_]:
        """Mask of edges used by more than two triangles."""
        return np.asarray(self.counts > 2, dtype=np.bool_)


def half_edges(triangles: NDArray[np.integer]) -> IntArray:
    """(3T, 2) directed half-edges ``(tri[k], tri[k+1])`` in triangle-major order."""
    t = np.asarray(triangles, dtype=np.int64)
    return np.stack([t, np.roll(t, -1, axis=1)], axis=2).reshape(-1, 2)


def edge_table(triangles: NDArray[np.integer]) -> EdgeTable:
    """Group the half-edges of ``triangles`` by undirected edge."""
    he = np.sort(half_edges(triangles), axis=1)
    if len(he) == 0:
        empty = np.zeros((0, 2), np.int64)
        return EdgeTable(empty, np.zeros(0, np.int64), np.zeros(0, np.int64))
    base = int(he.max()) + 1
    keys, inverse, counts = np.unique(
        he[:, 0] * base + he[:, 1], return_inverse=True, return_counts=True
    )
    edges = np.stack([keys // base, keys % base], axis=1)
    return EdgeTable(edges, counts.astype(np.int64), inverse.reshape(-1).astype(np.int64))


def degenerate_triangles(
    positions: NDArray[np.float64], triangles: NDArray[np.integer]
) -> NDArray[np.bool_]:
    """Mask of triangles with a repeated vertex or (near) zero area."""
    t = np.asarray(triangles)
    repeated = (t[:, 0] == t[:, 1]) | (t[:, 1] == t[:, 2]) | (t[:, 2] == t[:, 0])
    p = positions[t]
    cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    area2 = np.linalg.norm(cross, axis=1)
    longest = np.max(np.linalg.norm(p - np.roll(p, 1, axis=1), axis=2), axis=1)
    flat = area2 <= 1e-12 * np.maximum(longest, 1e-300) ** 2
    return np.asarray(repeated | flat)


def _manifold_pairs(table: EdgeTable) -> tuple[IntArray, IntArray]:
    """Triangle index pairs (a, b) sharing a manifold edge, and the half-edge of each."""
    order = np.argsort(table.half_edge, kind="stable")
    sorted_edges = table.half_edge[order]
    starts = np.searchsorted(sorted_edges, np.flatnonzero(table.counts == 2))
    ha = order[starts]
    hb = order[starts + 1]
    return ha, hb


def sheets(triangles: NDArray[np.integer], table: EdgeTable | None = None) -> tuple[int, IntArray]:
    """Label triangles by sheet (connected across manifold edges): (count, labels)."""
    n = len(triangles)
    table = edge_table(triangles) if table is None else table
    ha, hb = _manifold_pairs(table)
    graph = coo_matrix((np.ones(len(ha)), (ha // 3, hb // 3)), shape=(n, n))
    count, labels = connected_components(graph, directed=False)
    return int(count), _relabel_by_first(labels.astype(np.int64))


def bodies(triangles: NDArray[np.integer], vertex_count: int) -> tuple[int, IntArray]:
    """Label triangles by body (connected through shared edges of any kind): (count, labels)."""
    table = edge_table(triangles)
    n = len(triangles)
    tri = np.repeat(np.arange(n), 3)
    edge_of = table.half_edge
    graph = coo_matrix((np.ones(len(tri)), (tri, edge_of)), shape=(n, len(table.counts)))
    adjacency = (graph @ graph.T).tocsr()
    count, labels = connected_components(adjacency, directed=False)
    return int(count), _relabel_by_first(labels.astype(np.int64))


def vertex_components(triangles: NDArray[np.integer], vertex_count: int) -> int:
    """Number of parts connected through shared vertices (counting only used vertices)."""
    t = np.asarray(triangles, dtype=np.int64)
    if len(t) == 0:
        return 0
    rows = np.concatenate([t[:, 0], t[:, 1]])
    cols = np.concatenate([t[:, 1], t[:, 2]])
    graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(vertex_count, vertex_count))
    _, labels = connected_components(graph, directed=False)
    return len(np.unique(labels[np.unique(t)]))


def _relabel_by_first(labels: IntArray) -> IntArray:
    """Renumber labels in order of first appearance (deterministic, stable)."""
    _, first = np.unique(labels, return_index=True)
    rank = np.empty(len(first), np.int64)
    rank[np.argsort(np.argsort(first))] = np.arange(len(first))
    mapping = np.empty(labels.max() + 1 if len(labels) else 0, np.int64)
    mapping[np.unique(labels)] = rank
    return mapping[labels]


def orientation_flips(
    triangles: NDArray[np.integer], table: EdgeTable | None = None
) -> tuple[NDArray[np.bool_], int]:
    """Flips making each sheet consistently wound, and the count of conflicting edges left.

    Returns ``(flip, conflicts)``: ``flip[t]`` says whether to reverse triangle t (the first
    triangle of each sheet keeps its winding); ``conflicts`` counts manifold edges still
    used twice in the same direction after flipping (non-orientable sheets).
    """
    n = len(triangles)
    if n == 0:
        return np.zeros(0, bool), 0
    table = edge_table(triangles) if table is None else table
    ha, hb = _manifold_pairs(table)
    he = half_edges(triangles)
    same = he[ha, 0] == he[hb, 0]  # both traverse the edge the same way: inconsistent
    a, b = ha // 3, hb // 3
    graph = coo_matrix(
        (
            np.concatenate([same, same]).astype(np.int8) + 1,
            (np.concatenate([a, b]), np.concatenate([b, a])),
        ),
        shape=(n, n),
    ).tocsr()
    # One breadth-first traversal over all sheets: a virtual node n links to the first
    # triangle of every sheet, so the cost is linear in the mesh, however many sheets.
    _, labels = connected_components(graph, directed=False)
    _, roots = np.unique(labels, return_index=True)
    links = np.ones(len(roots), np.int8)
    augmented = coo_matrix(
        (
            np.concatenate([graph.tocoo().data, links, links]),
            (
                np.concatenate([graph.tocoo().row, np.full(len(roots), n), roots]),
                np.concatenate([graph.tocoo().col, roots, np.full(len(roots), n)]),
            ),
        ),
        shape=(n + 1, n + 1),
    ).tocsr()
    order, pred = breadth_first_order(augmented, n, directed=False, return_predecessors=True)
    nodes = order[1:]
    # edge data is 1 (consistent) or 2 (inconsistent) for the tree edge pred -> node
    parity = np.zeros(n + 1, bool)
    parity[nodes] = np.asarray(augmented[pred[nodes], nodes]).reshape(-1) == 2
    flip_list = [False] * (n + 1)
    par_list = parity.tolist()
    pred_list = pred.tolist()
    for node in nodes.tolist():
        flip_list[node] = flip_list[pred_list[node]] ^ par_list[node]
    flip = np.asarray(flip_list[:n], bool)
    conflicts = int(np.count_nonzero(same ^ flip[a] ^ flip[b]))
    return flip, conflicts


def boundary_loops(
    triangles: NDArray[np.integer], table: EdgeTable | None = None
) -> list[IntArray]:
    """Closed loops of boundary half-edges, each as the vertex sequence in edge direction.

    Loops are traced along the direction the boundary half-edges have in their triangles;
    at a vertex with several outgoing boundary edges the smallest vertex index is taken
    first, so tracing is deterministic.
    """
    table = edge_table(triangles) if table is None else table
    he = half_edges(triangles)
    bmask = table.counts[table.half_edge] == 1
    bh = he[bmask]
    if len(bh) == 0:
        return []
    order = np.lexsort((bh[:, 1], bh[:, 0]))
    bh = bh[order]
    used = np.zeros(len(bh), bool)
    starts = np.searchsorted(bh[:, 0], bh[:, 0], side="left")
    first_of: dict[int, int] = {}
    for i, s in enumerate(starts):
        first_of.setdefault(int(bh[i, 0]), int(s))
    loops: list[IntArray] = []
    for i in range(len(bh)):
        if used[i]:
            continue
        loop = [int(bh[i, 0])]
        used[i] = True
        current = int(bh[i, 1])
        start = loop[0]
        while current != start:
            j = first_of.get(current)
            if j is None:
                break
            k = j
            while k < len(bh) and bh[k, 0] == current and used[k]:
                k += 1
            if k >= len(bh) or bh[k, 0] != current:
                break
            used[k] = True
            loop.append(current)
            current = int(bh[k, 1])
        loops.append(np.asarray(loop, np.int64))
    return loops


def signed_volume(positions: NDArray[np.float64], triangles: NDArray[np.integer]) -> float:
    """Signed enclosed volume (positive for outward winding of a closed mesh)."""
    p = positions[np.asarray(triangles)]
    centre = positions.mean(axis=0) if len(positions) else np.zeros(3)
    a, b, c = p[:, 0] - centre, p[:, 1] - centre, p[:, 2] - centre
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def shell_volumes(
    positions: NDArray[np.float64], triangles: NDArray[np.integer], labels: IntArray, count: int
) -> NDArray[np.float64]:
    """Signed volume of each closed shell (triangles labelled ``0 … count-1``)."""
    p = positions[np.asarray(triangles)]
    centre = positions.mean(axis=0) if len(positions) else np.zeros(3)
    a, b, c = p[:, 0] - centre, p[:, 1] - centre, p[:, 2] - centre
    per = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
    return np.bincount(labels, weights=per, minlength=count).astype(np.float64)


def box_overlap_pairs(
    lo: NDArray[np.float64], hi: NDArray[np.float64], limit: int = 1_000_000
) -> NDArray[np.int64] | None:
    """Pairs (i, j), i < j, of boxes ``[lo, hi]`` whose interiors overlap (sort and sweep on
    x); ``None`` when more than ``limit`` candidate pairs would have to be tested."""
    n = len(lo)
    if n < 2:
        return np.zeros((0, 2), np.int64)
    order = np.argsort(lo[:, 0], kind="stable")
    los, his = lo[order], hi[order]
    ends = np.searchsorted(los[:, 0], his[:, 0], side="left")
    counts = np.maximum(ends - np.arange(n) - 1, 0)
    total = int(counts.sum())
    if total > limit:
        return None
    i = np.repeat(np.arange(n), counts)
    j = i + 1 + (np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts))
    hit = np.all((los[i] < his[j]) & (los[j] < his[i]), axis=1)
    pairs = np.sort(np.stack([order[i[hit]], order[j[hit]]], axis=1), axis=1)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))].astype(np.int64)
