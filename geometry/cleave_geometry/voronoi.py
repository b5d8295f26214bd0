"""Exact Voronoi cells of a point set, clipped to a convex polytope."""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from itertools import chain
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from cleave_geometry import _voronoi_kernel as _k
from cleave_geometry.errors import GeometryError
from cleave_geometry.polytope import ConvexPolytope

FloatArray = NDArray[np.float64]

#: How many nearest sites each cell is first clipped against; cells that are not
#: closed off by then fall back to every site in distance order.
DEFAULT_NEIGHBOURS = 64

_Part = tuple[NDArray[np.int64], tuple[NDArray[Any], ...]]

#: Sites closer than this (times the region's radius) are refused as coincident: cells
#: thinner than that carry no meaning for fracture and are numerically ill-conditioned.
MIN_SEPARATION = 1e-6

#: Version of the cell algorithm; part of every pattern's identity.
ALGORITHM_VERSION = 1


@dataclass(frozen=True, eq=False)
class VoronoiCells:
    """Flat arrays describing every cell (cell ``i`` uses rows ``off[i]:off[i+1]``).

    * ``vertices`` (V, 3), per cell ``cell_vertex_offsets``;
    * faces per cell ``cell_face_offsets``; each face's vertices are
      ``face_vertices[face_vertex_offsets[f]:face_vertex_offsets[f+1]]``, indices local
      to the cell's vertex block, counter-clockwise seen from outside;
    * ``face_neighbors[f]``: the site across the face, or ``-1 - k`` for region plane k;
    * ``face_normals``/``face_offsets``: the exact plane of the face (unit outward normal n,
      n·x = offset); ``face_areas``; per cell ``volumes`` and ``centroids``.
    """

    sites: FloatArray
    cell_vertex_offsets: NDArray[np.int64]
    vertices: FloatArray
    cell_face_offsets: NDArray[np.int64]
    face_vertex_offsets: NDArray[np.int64]
    face_vertices: NDArray[np.int32]
    face_neighbors: NDArray[np.int32]
    face_normals: FloatArray
    face_offsets: FloatArray
    face_areas: FloatArray
    volumes: FloatArray
    centroids: FloatArray

    @property
    def count(self) -> int:
        """Number of cells."""
        return int(self.sites.shape[0])

    def transformed(self, matrix: FloatArray) -> VoronoiCells:
        """The image of every cell under the linear map ``x -> matrix @ x`` (det > 0)."""
        m = np.asarray(matrix, dtype=np.float64)
        det = float(np.linalg.det(m))
        if not det > 0:
            raise GeometryError("cells can only be mapped by an orientation-preserving matrix")
        normals = self.face_normals @ np.linalg.inv(m)  # rows: (M^-T n)^T
        scale = np.linalg.norm(normals, axis=1)
        verts = self.vertices @ m.T
        return VoronoiCells(
            sites=self.sites @ m.T,
            cell_vertex_offsets=self.cell_vertex_offsets,
            vertices=verts,
            cell_face_offsets=self.cell_face_offsets,
            face_vertex_offsets=self.face_vertex_offsets,
            face_vertices=self.face_vertices,
            face_neighbors=self.face_neighbors,
            face_normals=normals / scale[:, None],
            face_offsets=self.face_offsets / scale,
            face_areas=face_areas(
                verts,
                self.cell_vertex_offsets,
                self.cell_face_offsets,
                self.face_vertex_offsets,
                self.face_vertices,
            ),
            volumes=self.volumes * det,
            centroids=self.centroids @ m.T,
        )


def face_areas(
    vertices: FloatArray,
    cell_vertex_offsets: NDArray[np.int64],
    cell_face_offsets: NDArray[np.int64],
    face_vertex_offsets: NDArray[np.int64],
    face_vertices: NDArray[np.int32],
) -> FloatArray:
    """Area of every polygon face (Newell's method), vectorised over all faces."""
    n_faces = len(face_vertex_offsets) - 1
    lengths = np.diff(face_vertex_offsets)
    face_cell = np.repeat(np.arange(len(cell_face_offsets) - 1), np.diff(cell_face_offsets))
    base = np.repeat(cell_vertex_offsets[face_cell], lengths)
    cur = face_vertices.astype(np.int64) + base
    # The next vertex around each face: shift by one inside each face's run.
    pos = np.arange(len(cur)) - np.repeat(face_vertex_offsets[:-1], lengths)
    nxt_pos = np.where(
        pos + 1 < np.repeat(lengths, lengths),
        np.arange(len(cur)) + 1,
        np.repeat(face_vertex_offsets[:-1], lengths),
    )
    a = vertices[cur]
    b = vertices[cur[nxt_pos]]
    terms = np.cross(a, b)
    owner = np.repeat(np.arange(n_faces), lengths)
    total = np.zeros((n_faces, 3))
    np.add.at(total, owner, terms)
    return np.asarray(0.5 * np.linalg.norm(total, axis=1))


def voronoi_cells(
    sites: FloatArray,
    region: ConvexPolytope,
    neighbours: int = DEFAULT_NEIGHBOURS,
    threads: int | None = None,
    progress: Callable[[float], None] | None = None,
) -> VoronoiCells:
    """Voronoi cells of ``sites`` (n, 3) inside ``region``; deterministic for the same input.

    Every site must lie strictly inside the region and no two sites may coincide.
    ``threads`` (default: the machine's cores) only changes speed, never the result;
    ``progress`` is called with the fraction done.
    """
    if threads is None:
        threads = os.cpu_count() or 1
    pts = np.ascontiguousarray(sites, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] == 0:
        raise GeometryError("sites must be a non-empty array of shape (n, 3)")
    if not np.all(np.isfinite(pts)):
        raise GeometryError("sites must be finite")
    scale = max(region.bounding_radius(), 1e-300)
    eps = 1e-12 * scale
    inside = np.all(pts @ region.normals.T < region.offsets - eps, axis=1)
    if not np.all(inside):
        bad = int(np.flatnonzero(~inside)[0])
        raise GeometryError(f"site {bad} {pts[bad].tolist()} is not strictly inside the region")
    n = pts.shape[0]
    tree = cKDTree(pts)
    passes = _Passes(pts, _region_buffer(region), eps, threads, progress or (lambda _f: None))
    parts = passes.first(tree, min(neighbours, n - 1), MIN_SEPARATION * scale)
    retry = np.concatenate([ids[res[0] == _k.INCOMPLETE] for ids, res in parts])
    if len(retry):
        off2, idx2 = _cutting_candidates(tree, pts, parts, retry, 8.0 * eps, threads)
        parts += passes.run(retry, off2, idx2)
    order, merged = _merge(parts)
    passes.report(1.0)
    (
        status,
        cell_voff,
        verts,
        cell_foff,
        face_voff,
        face_verts,
        face_labels,
        face_areas,
        volumes,
        centroids,
    ) = _gather(order, merged, n)
    bad_cells = np.flatnonzero(status != _k.OK)
    if len(bad_cells):
        i = int(bad_cells[0])
        reason = {
            _k.ERR_EMPTY: "is empty",
            _k.ERR_OVERFLOW: "exceeds the kernel's size limits",
            _k.ERR_TOPOLOGY: "hit a degenerate configuration",
        }[int(status[i])]
        raise GeometryError(f"Voronoi cell {i} {reason}; check the sites for near-duplicates")

    labels = face_labels.astype(np.int32)
    owner = np.repeat(np.arange(n), np.diff(cell_foff))
    normals = np.empty((len(labels), 3))
    offsets = np.empty(len(labels))
    interior = labels >= 0
    other = labels[interior]
    this = owner[interior]
    diff = pts[other] - pts[this]
    nrm = diff / np.linalg.norm(diff, axis=1)[:, None]
    normals[interior] = nrm
    offsets[interior] = np.einsum("ij,ij->i", nrm, 0.5 * (pts[this] + pts[other]))
    plane = -1 - labels[~interior]
    normals[~interior] = region.normals[plane]
    offsets[~interior] = region.offsets[plane]
    return VoronoiCells(
        sites=pts,
        cell_vertex_offsets=cell_voff,
        vertices=verts,
        cell_face_offsets=cell_foff,
        face_vertex_offsets=face_voff,
        face_vertices=face_verts.astype(np.int32),
        face_neighbors=labels,
        face_normals=normals,
        face_offsets=offsets,
        face_areas=face_areas,
        volumes=volumes,
        centroids=centroids,
    )


def _chunks(count: int, threads: int) -> list[tuple[int, int]]:
    """Split ``range(count)`` into contiguous chunks of at most about 1024 cells, as many
    as a multiple of ``threads`` (each thread gets an equal share) while each holds at
    least 64 cells."""
    rounds = -(-count // (1024 * max(1, threads)))
    parts = max(1, min(-(-count // 64), max(1, threads) * rounds))
    bounds = np.linspace(0, count, parts + 1).astype(int)
    return [(int(bounds[p]), int(bounds[p + 1])) for p in range(parts)]


class _Passes:
    """Runs the kernel over chunks of cells on a thread pool and reports progress."""

    def __init__(
        self,
        pts: FloatArray,
        region_buffer: tuple[NDArray[Any], ...],
        eps: float,
        threads: int,
        progress: Callable[[float], None],
    ) -> None:
        self.pts = pts
        self.region_buffer = region_buffer
        self.eps = eps
        self.threads = max(1, threads)
        self.report = progress
        self.done = 0

    def _map(self, work: Callable[[tuple[int, int]], Any], count: int) -> list[Any]:
        chunks = _chunks(count, self.threads)
        out = []
        with ThreadPoolExecutor(min(self.threads, len(chunks))) as pool:
            for part in pool.map(work, chunks):
                out.append(part)
                self.done += chunks[len(out) - 1][1] - chunks[len(out) - 1][0]
                self.report(min(1.0, self.done / (1.25 * len(self.pts))))
        return out

    def first(self, tree: cKDTree, k: int, separation: float) -> list[_Part]:
        """Every cell clipped by its ``k`` nearest sites (queried per chunk, on the
        chunk's thread); refuses sites closer than ``separation``."""
        pts = self.pts

        def chunk(bounds: tuple[int, int]) -> _Part | tuple[int, int]:
            lo, hi = bounds
            ids = np.arange(lo, hi, dtype=np.int64)
            if k > 0:
                dist, knn = tree.query(pts[lo:hi], k=k + 1)
                close = np.flatnonzero(dist[:, 1] < separation)
                if len(close):
                    c = int(close[0])
                    return lo + c, int(knn[c, 1] if knn[c, 0] == lo + c else knn[c, 0])
                # With no coincident sites, query() lists each point itself first.
                idx = np.ascontiguousarray(knn[:, 1:], dtype=np.int64).ravel()
            else:
                idx = np.zeros(0, dtype=np.int64)
            off = np.arange(hi - lo + 1, dtype=np.int64) * k
            res = _k.voronoi_cells_kernel(pts, ids, off, idx, False, self.region_buffer, self.eps)
            return ids, res

        parts = self._map(chunk, len(pts))
        close = [p for p in parts if isinstance(p[0], int)]
        if close:
            a, b = sorted(min(close))
            raise GeometryError(
                f"sites {a} and {b} coincide (closer than {separation:g}, "
                "the smallest cell size supported)"
            )
        return parts

    def run(
        self, ids: NDArray[np.int64], off: NDArray[np.int64], idx: NDArray[np.int64]
    ) -> list[_Part]:
        """The cells ``ids``, cell ``ids[c]`` clipped by ``idx[off[c]:off[c+1]]``: every
        site that can reach it."""

        def chunk(bounds: tuple[int, int]) -> _Part:
            lo, hi = bounds
            res = _k.voronoi_cells_kernel(
                self.pts,
                ids[lo:hi],
                off[lo : hi + 1] - off[lo],
                idx[off[lo] : off[hi]],
                True,
                self.region_buffer,
                self.eps,
            )
            return ids[lo:hi], res

        return self._map(chunk, len(ids))


def _cutting_candidates(
    tree: cKDTree,
    pts: FloatArray,
    parts: list[_Part],
    retry: NDArray[np.int64],
    eps: float,
    threads: int = 1,
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Every site that can still cut each partial cell in ``retry``, nearest first.

    A site q cuts a cell of site p only if some vertex v is closer to q than to p, so
    the candidates are the union over the partial cell's vertices v of the balls
    ``|q - v| < |v - p|``: exact, and much tighter than one ball of twice the cell's
    radius around p when cells are long (coplanar sites give prisms).
    """
    owner_parts = []
    vert_parts = []
    for ids, res in parts:
        bad = np.flatnonzero(res[0] == _k.INCOMPLETE)
        if not len(bad):
            continue
        voff = res[2]
        counts = voff[bad + 1] - voff[bad]
        rows = _block_rows(np.diff(voff), bad)
        owner_parts.append(np.repeat(ids[bad], counts))
        vert_parts.append(res[3][rows])
    owner = np.concatenate(owner_parts)
    verts = np.concatenate(vert_parts)
    radii = np.linalg.norm(verts - pts[owner], axis=1) * (1.0 + 1e-9) + eps
    lists = tree.query_ball_point(verts, radii, workers=threads, return_sorted=False)
    lengths = np.fromiter(map(len, lists), dtype=np.int64, count=len(lists))
    cell = np.repeat(owner, lengths)
    cand = np.fromiter(chain.from_iterable(lists), dtype=np.int64, count=int(lengths.sum()))
    # Unique (cell, candidate) pairs, without the cell's own site.
    keep = cand != cell
    key = np.unique(cell[keep] * len(pts) + cand[keep])
    cell, cand = key // len(pts), key % len(pts)
    # ``retry`` lists cells in chunk order: increasing, so rows are found by bisection.
    slot = np.searchsorted(retry, cell)
    diff = pts[cand] - pts[cell]
    dist = np.einsum("ij,ij->i", diff, diff)
    order = np.lexsort((cand, dist, slot))
    cand, slot = cand[order], slot[order]
    off = np.zeros(len(retry) + 1, dtype=np.int64)
    np.cumsum(np.bincount(slot, minlength=len(retry)), out=off[1:])
    return off, cand


def _merge(parts: list[_Part]) -> tuple[NDArray[np.int64], dict[str, NDArray[Any]]]:
    """Concatenate kernel results; per-cell counts replace offsets."""
    ids = np.concatenate([p[0] for p in parts])
    res = [p[1] for p in parts]
    merged = {
        "status": np.concatenate([r[0] for r in res]),
        "nverts": np.concatenate([np.diff(r[2]) for r in res]),
        "verts": np.concatenate([r[3] for r in res]),
        "nfaces": np.concatenate([np.diff(r[4]) for r in res]),
        "flen": np.concatenate([np.diff(r[5]) for r in res]),
        "fverts": np.concatenate([r[6] for r in res]),
        "labels": np.concatenate([r[7] for r in res]),
        "areas": np.concatenate([r[8] for r in res]),
        "volumes": np.concatenate([r[10] for r in res]),
        "centroids": np.concatenate([r[11] for r in res]),
    }
    return ids, merged


def _block_rows(counts: NDArray[np.int64], take: NDArray[np.int64]) -> NDArray[np.int64]:
    """Row indices that lay out the blocks ``take`` (block sizes ``counts``) in that order."""
    rows: NDArray[np.int64] = _k.block_rows(
        np.ascontiguousarray(counts, dtype=np.int64), np.ascontiguousarray(take, dtype=np.int64)
    )
    return rows


def _gather(ids: NDArray[np.int64], m: dict[str, NDArray[Any]], n: int) -> tuple[NDArray[Any], ...]:
    """Put merged per-cell blocks in cell order 0..n-1 (a cell computed twice keeps its OK run)."""
    # Later parts (retries) override earlier ones: take, per cell, its last occurrence.
    last = np.full(n, -1, dtype=np.int64)
    last[ids] = np.arange(len(ids), dtype=np.int64)
    vrows = _block_rows(m["nverts"], last)
    frows = _block_rows(m["nfaces"], last)
    fvrows = _block_rows(m["flen"], frows)
    cell_voff = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(m["nverts"][last], out=cell_voff[1:])
    cell_foff = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(m["nfaces"][last], out=cell_foff[1:])
    face_voff = np.zeros(len(frows) + 1, dtype=np.int64)
    np.cumsum(m["flen"][frows], out=face_voff[1:])
    return (
        m["status"][last],
        cell_voff,
        m["verts"][vrows],
        cell_foff,
        face_voff,
        m["fverts"][fvrows],
        m["labels"][frows],
        m["areas"][frows],
        m["volumes"][last],
        m["centroids"][last],
    )


def _region_buffer(
    region: ConvexPolytope,
) -> tuple[FloatArray, NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """The region as the kernel's polytope buffer: vertices, face offsets, face vertices
    and every face's label (``-1 - k`` for plane ``k``) as a one-column record."""
    lengths = np.array([len(f) for f in region.faces], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
    fvert = np.concatenate(region.faces).astype(np.int64)
    labels = (-1 - np.arange(len(region.faces), dtype=np.int64)).reshape(-1, 1)
    return np.ascontiguousarray(region.vertices), offsets, fvert, labels
