"""The support graph: which fragments share cut faces, and the shared area."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cleave.engine.attributes.assemble import Assembled
from cleave.engine.physics._bonds_kernel import contact_pairs
from cleave.engine.placement.cells import AlignedCells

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
    if not parts:
        return out
    voff = np.zeros(len(parts) + 1, dtype=np.int64)
    toff = np.zeros(len(parts) + 1, dtype=np.int64)
    np.cumsum([len(p.mesh.positions) for p in parts], out=voff[1:])
    np.cumsum([len(p.mesh.triangles) for p in parts], out=toff[1:])
    cut = np.concatenate([p.cut for p in parts])
    if not cut.any():
        return out
    code = np.concatenate([p.code for p in parts])
    key = np.zeros(len(code), dtype=np.int64)
    key[cut] = _key_codes(cells, code[cut], broken)
    pa, pb, area = contact_pairs(
        np.ascontiguousarray(np.concatenate([p.mesh.positions for p in parts]), dtype=np.float64),
        np.ascontiguousarray(np.concatenate([p.mesh.triangles for p in parts]), dtype=np.int64),
        cut,
        key,
        voff,
        toff,
        tol,
    )
    for i, j, a in zip(pa.tolist(), pb.tolist(), area.tolist(), strict=True):
        out[i][j] = out[i].get(j, 0.0) + a
        out[j][i] = out[j].get(i, 0.0) + a
    return out
