"""The support graph: which fragments share cut faces, and the shared area."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cleave.engine.assemble import Assembled
from cleave.engine.cells import AlignedCells

ContactKey = tuple[str, int, int]


def contact_keys(
    cells: AlignedCells, codes: NDArray[np.int64], broken: NDArray[np.bool_]
) -> list[ContactKey]:
    """The contact surface each cutter code lies on, named the same from both sides:
    ``("p", a, b)`` between broken cells ``a < b``, ``("f", row, 0)`` between a broken
    cell's face ``row`` and the remainder, ``("r", k, 0)`` on region plane ``k``."""
    n_faces = len(cells.face_neighbors)
    owner = np.searchsorted(cells.cell_face_offsets, codes, side="right") - 1
    out: list[ContactKey] = []
    for code, own in zip(codes.tolist(), owner.tolist(), strict=True):
        if code >= n_faces:
            out.append(("r", code - n_faces, 0))
            continue
        nb = int(cells.face_neighbors[code])
        if nb < 0:
            out.append(("r", -1 - nb, 0))
        elif broken[nb]:
            out.append(("p", min(own, nb), max(own, nb)))
        else:
            out.append(("f", code, 0))
    return out


def _key_codes(
    cells: AlignedCells, codes: NDArray[np.int64], broken: NDArray[np.bool_]
) -> NDArray[np.int64]:
    """:func:`contact_keys` as integers (vectorised)."""
    n = cells.count
    n_faces = len(cells.face_neighbors)
    span = np.int64(max(n * n, n_faces) + len(cells.region_normals) + 1)
    is_region = codes >= n_faces
    safe = np.where(is_region, 0, codes)
    nb = cells.face_neighbors[safe].astype(np.int64)
    owner = np.searchsorted(cells.cell_face_offsets, safe, side="right") - 1
    out = np.empty(len(codes), dtype=np.int64)
    reg = is_region | (nb < 0)
    k = np.where(is_region, codes - n_faces, -1 - nb)
    out[reg] = span + k[reg]
    pair = ~reg & broken[np.maximum(nb, 0)]
    lo = np.minimum(owner, nb)
    hi = np.maximum(owner, nb)
    out[pair] = 2 * span + (lo * n + hi)[pair]
    rest = ~reg & ~pair
    out[rest] = 3 * span + codes[rest]
    return out


def bond_graph(
    parts: list[Assembled], cells: AlignedCells, broken: NDArray[np.bool_], tol: float
) -> list[dict[int, float]]:
    """Per fragment, the neighbouring fragments and the shared cut area.

    Two fragments are bonded on a contact surface when the bounding boxes of their cut
    triangles there overlap; the area is the smaller of the two sides (exact when each
    side is one island).
    """
    out: list[dict[int, float]] = [{} for _ in parts]
    owner_l, code_l, corner_l = [], [], []
    for i, part in enumerate(parts):
        cut = np.flatnonzero(part.cut)
        if len(cut) == 0:
            continue
        owner_l.append(np.full(len(cut), i, dtype=np.int64))
        code_l.append(part.code[cut])
        corner_l.append(part.mesh.positions[part.mesh.triangles[cut]])
    if not owner_l:
        return out
    owner = np.concatenate(owner_l)
    c = np.concatenate(corner_l)
    key = _key_codes(cells, np.concatenate(code_l), broken)
    area = 0.5 * np.linalg.norm(np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]), axis=1)
    order = np.lexsort((owner, key))
    key, owner, area, c = key[order], owner[order], area[order], c[order]
    start = np.flatnonzero(np.r_[True, (key[1:] != key[:-1]) | (owner[1:] != owner[:-1])])
    g_key, g_owner = key[start], owner[start]
    g_area = np.add.reduceat(area, start)
    g_lo = np.minimum.reduceat(c.min(axis=1), start)
    g_hi = np.maximum.reduceat(c.max(axis=1), start)
    kstart = np.flatnonzero(np.r_[True, g_key[1:] != g_key[:-1]])
    kend = np.r_[kstart[1:], len(g_key)]
    lo_l, hi_l = (g_lo - tol).tolist(), g_hi.tolist()
    own_l, area_l = g_owner.tolist(), g_area.tolist()
    for s0, s1 in zip(kstart.tolist(), kend.tolist(), strict=True):
        for x in range(s0, s1):
            hx, lx = hi_l[x], lo_l[x]
            for y in range(x + 1, s1):
                hy, ly = hi_l[y], lo_l[y]
                if (
                    hx[0] < ly[0]
                    or hx[1] < ly[1]
                    or hx[2] < ly[2]
                    or hy[0] < lx[0]
                    or hy[1] < lx[1]
                    or hy[2] < lx[2]
                ):
                    continue
                i, j = own_l[x], own_l[y]
                a = min(area_l[x], area_l[y])
                out[i][j] = out[i].get(j, 0.0) + a
                out[j][i] = out[j].get(i, 0.0) + a
    return out
