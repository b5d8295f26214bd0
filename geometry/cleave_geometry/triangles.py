"""Row-wise operations on triangles: cross products and the volume a triangle mesh
encloses."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise cross product: the same products and differences as ``np.cross``, which
    costs three times as much on small arrays."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def enclosed_volume(positions: FloatArray, triangles: NDArray[np.integer]) -> float:
    """The signed volume of the triangles' fans from the origin (the enclosed volume of
    a closed, outward-wound mesh)."""
    c = positions[np.asarray(triangles, dtype=np.int64)]
    return corner_volume(c)


def corner_volume(corners: FloatArray) -> float:
    """:func:`enclosed_volume` of triangles given by their corners ``(n, 3, 3)``."""
    return (
        float(np.einsum("ij,ij->i", corners[:, 0], cross(corners[:, 1], corners[:, 2])).sum()) / 6.0
    )


def enclosed_volumes(
    meshes: Sequence[tuple[FloatArray, NDArray[np.integer]]],
) -> list[float]:
    """:func:`enclosed_volume` of each ``(positions, triangles)``, the fans of all of them
    computed at once (the same numbers: each mesh's fans are summed on their own)."""
    if not meshes:
        return []
    tris = [np.asarray(t, dtype=np.int64) for _, t in meshes]
    positions = [np.asarray(p) for p, _ in meshes]
    if len({p.dtype for p in positions}) == 1:
        # one gather: every mesh's triangles shifted to its rows of all positions
        shift = np.cumsum([0] + [len(p) for p in positions[:-1]])
        rows = np.concatenate(tris) + np.repeat(shift, [len(t) for t in tris])[:, None]
        corners = np.concatenate(positions)[rows]
    else:  # mixed precisions: the corners gathered one mesh at a time (then widened)
        corners = np.concatenate([p[t] for p, t in zip(positions, tris, strict=True)])
    fans = np.einsum("ij,ij->i", corners[:, 0], cross(corners[:, 1], corners[:, 2]))
    ends = np.cumsum([len(t) for t in tris]).tolist()
    return [float(fans[a:b].sum()) / 6.0 for a, b in zip([0, *ends[:-1]], ends, strict=True)]
