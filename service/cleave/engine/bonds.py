"""The support graph: which fragments share cut faces, and the shared area."""

from __future__ import annotations

from collections import defaultdict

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


def bond_graph(
    parts: list[Assembled], cells: AlignedCells, broken: NDArray[np.bool_], tol: float
) -> list[dict[int, float]]:
    """Per fragment, the neighbouring fragments and the shared cut area.

    Two fragments are bonded on a contact surface when the bounding boxes of their cut
    triangles there overlap; the area is the smaller of the two sides (exact when each
    side is one island).
    """
    groups: dict[ContactKey, list[tuple[int, float, NDArray[np.float64], NDArray[np.float64]]]]
    groups = defaultdict(list)
    for i, part in enumerate(parts):
        cut = np.flatnonzero(part.cut)
        if len(cut) == 0:
            continue
        mesh = part.mesh
        c = mesh.positions[mesh.triangles[cut]]
        area = 0.5 * np.linalg.norm(np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]), axis=1)
        keys = contact_keys(cells, part.code[cut], broken)
        by: dict[ContactKey, list[int]] = defaultdict(list)
        for j, k in enumerate(keys):
            by[k].append(j)
        for k, rows in by.items():
            sel = c[rows].reshape(-1, 3)
            groups[k].append((i, float(area[rows].sum()), sel.min(axis=0), sel.max(axis=0)))
    out: list[dict[int, float]] = [{} for _ in parts]
    for entries in groups.values():
        for x in range(len(entries)):
            i, ai, lo_i, hi_i = entries[x]
            for y in range(x + 1, len(entries)):
                j, aj, lo_j, hi_j = entries[y]
                if i == j:
                    continue
                if np.any(hi_i < lo_j - tol) or np.any(hi_j < lo_i - tol):
                    continue
                a = min(ai, aj)
                out[i][j] = out[i].get(j, 0.0) + a
                out[j][i] = out[j].get(i, 0.0) + a
    return out
