"""Independent checks of bounded Voronoi cells (used by geometry and pattern tests).

Vectorised over all cells (numpy only; nothing from the code under test is reused), so
patterns of thousands of cells are checked in full.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cleave_geometry import ConvexPolytope, VoronoiCells


def assert_valid_cells(cells: VoronoiCells, region: ConvexPolytope, tol: float = 1e-9) -> None:
    """Every invariant the pattern issue lists, checked from the flat arrays."""
    n = cells.count
    region_volume = region.volume
    cvo, cfo, fvo = cells.cell_vertex_offsets, cells.cell_face_offsets, cells.face_vertex_offsets
    nf = len(fvo) - 1
    face_cell = np.repeat(np.arange(n), np.diff(cfo))
    flen = np.diff(fvo)
    assert np.all(flen >= 3), "a face has fewer than 3 vertices"
    fv_face = np.repeat(np.arange(nf), flen)
    gv = cells.face_vertices.astype(np.int64) + cvo[face_cell[fv_face]]
    scale = max(1.0, float(np.abs(cells.vertices).max()))

    # Volumes: positive, summing to the region's (divergence theorem, own computation).
    assert np.all(cells.volumes > 0), "empty cell"
    assert abs(cells.volumes.sum() - region_volume) <= 1e-9 * region_volume
    pos = np.arange(len(gv)) - np.repeat(fvo[:-1], flen)
    nxt = np.where(
        pos + 1 < np.repeat(flen, flen), np.arange(len(gv)) + 1, np.repeat(fvo[:-1], flen)
    )
    a, b = cells.vertices[gv], cells.vertices[gv[nxt]]
    newell = np.zeros((nf, 3))
    np.add.at(newell, fv_face, 0.5 * np.cross(a, b))
    area = np.linalg.norm(newell, axis=1)
    first = cells.vertices[gv[fvo[:-1]]]
    vol = np.bincount(face_cell, weights=np.einsum("ij,ij->i", first, newell) / 3.0, minlength=n)
    assert np.allclose(vol, cells.volumes, rtol=1e-9, atol=1e-12), "volumes disagree"
    assert np.allclose(area, cells.face_areas, rtol=1e-9, atol=1e-12), "face areas disagree"

    # Planes: unit normals; every face vertex on its face's plane; outward winding.
    assert np.allclose(np.linalg.norm(cells.face_normals, axis=1), 1.0)
    on_plane = np.einsum("ij,ij->i", a, cells.face_normals[fv_face]) - cells.face_offsets[fv_face]
    assert np.all(np.abs(on_plane) <= tol * scale), "a face vertex is off its plane"
    big = area > 1e-12
    assert np.all(np.einsum("ij,ij->i", newell, cells.face_normals)[big] > 0), "inward face"

    # Convex and containing the site: every vertex of a cell inside all its planes.
    nverts = np.diff(cvo)
    pair_face = np.repeat(np.arange(nf), nverts[face_cell])
    start = np.repeat(cvo[face_cell], nverts[face_cell])
    run = np.arange(len(pair_face)) - np.repeat(
        np.cumsum(nverts[face_cell]) - nverts[face_cell], nverts[face_cell]
    )
    s = np.einsum("ij,ij->i", cells.vertices[start + run], cells.face_normals[pair_face])
    assert np.all(s <= cells.face_offsets[pair_face] + tol * scale), "a cell is not convex"
    site_s = np.einsum("ij,ij->i", cells.sites[face_cell], cells.face_normals)
    assert np.all(site_s < cells.face_offsets), "a cell does not contain its site"

    # Closed: every directed edge of a cell has its reverse exactly once.
    owner = face_cell[fv_face]
    m = int(max(1, nverts.max()))
    la, lb = cells.face_vertices.astype(np.int64), cells.face_vertices[nxt].astype(np.int64)
    fwd = (owner * m + la) * m + lb
    rev = (owner * m + lb) * m + la
    uniq, counts = np.unique(fwd, return_counts=True)
    assert np.all(counts == 1), "a directed edge appears twice in one cell"
    assert np.all(np.isin(rev, uniq)), "a cell is not closed"

    # Shared faces: each interior face in exactly two cells, opposite normals, equal area.
    nb = cells.face_neighbors.astype(np.int64)
    interior = nb >= 0
    fi = np.flatnonzero(interior)
    lo, hi = np.minimum(face_cell[fi], nb[fi]), np.maximum(face_cell[fi], nb[fi])
    key = lo * n + hi
    order = np.argsort(key, kind="stable")
    key, fi = key[order], fi[order]
    _, start_idx, cnt = np.unique(key, return_index=True, return_counts=True)
    lone = cnt == 1
    assert np.all(area[fi[start_idx[lone]]] <= 1e-10), "a shared face appears in one cell only"
    assert np.all(cnt <= 2), "a shared face appears more than twice"
    two = start_idx[cnt == 2]
    f1, f2 = fi[two], fi[two + 1]
    assert np.all(face_cell[f1] != face_cell[f2]), "a cell lists one neighbour twice"
    assert np.allclose(area[f1], area[f2], rtol=0, atol=1e-9 * max(1.0, float(area.max())))
    keep = np.maximum(area[f1], area[f2]) > 1e-10
    assert np.allclose(cells.face_normals[f1][keep], -cells.face_normals[f2][keep])


def assert_partition(
    cells: VoronoiCells,
    region: ConvexPolytope,
    samples: int = 4000,
    seed: int = 0,
    metric: NDArray[np.float64] | None = None,
) -> None:
    """Random points of the region: each inside exactly the cell of its nearest site
    (distance ``|metric^-1 (x - site)|`` for anisotropic patterns)."""
    rng = np.random.default_rng(seed)
    lo, hi = region.vertices.min(axis=0), region.vertices.max(axis=0)
    pts = rng.uniform(lo, hi, (samples * 2, 3))
    pts = pts[region.contains(pts, tol=-1e-9)][:samples]
    inv = np.eye(3) if metric is None else np.linalg.inv(metric)
    d2 = (((pts[:, None, :] - cells.sites[None, :, :]) @ inv.T) ** 2).sum(axis=2)
    nearest = np.argmin(d2, axis=1)
    hits = np.zeros(len(pts), dtype=int)
    owner = np.full(len(pts), -1)
    for i in range(cells.count):
        f0, f1 = cells.cell_face_offsets[i], cells.cell_face_offsets[i + 1]
        inside = np.all(
            pts @ cells.face_normals[f0:f1].T <= cells.face_offsets[f0:f1] + 1e-12, axis=1
        )
        hits += inside
        owner[inside] = i
    # Points exactly on a shared face may be in two cells; random points never are.
    assert np.all(hits == 1), "cells overlap or leave gaps"
    if cells.count > 1:
        sorted_d = np.sort(d2, axis=1)
        clear = sorted_d[:, 0] < sorted_d[:, 1] - 1e-9
        assert np.array_equal(owner[clear], nearest[clear]), "a point is not in its nearest cell"
