"""The benchmark's meshes: the shared real meshes (``CLEAVE_MESHES``) and a refined copy."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from cleave.prep.model import PreparedMesh, SurfaceMesh


def meshes_dir() -> Path:
    """``$CLEAVE_MESHES``, else ``../shared/meshes`` beside the checkout."""
    env = os.environ.get("CLEAVE_MESHES")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2].parent / "shared" / "meshes"


def mesh_path(name: str) -> Path:
    """A shared mesh by file name; a clear error when it is missing."""
    path = meshes_dir() / name
    if not path.is_file():
        raise SystemExit(f"cleave-bench: {path} not found (set CLEAVE_MESHES or pass --mesh)")
    return path


def _split_corners(x: Any) -> Any:
    if x is None:
        return None
    x0, x1, x2 = x[:, 0], x[:, 1], x[:, 2]
    h01, h12, h20 = (x0 + x1) / 2, (x1 + x2) / 2, (x2 + x0) / 2
    return np.concatenate(
        [
            np.stack([x0, h01, h20], 1),
            np.stack([h01, x1, h12], 1),
            np.stack([h20, h12, x2], 1),
            np.stack([h01, h12, h20], 1),
        ]
    ).astype(x.dtype)


def refine(prepared: PreparedMesh, times: int = 1) -> PreparedMesh:
    """The mesh with every triangle split in four (edge midpoints), ``times`` times: the
    same shape with 4^times as many triangles."""
    s = prepared.surface
    pos, tri = s.positions, s.triangles.astype(np.int64)
    uv, nrm = s.corner_uvs, s.corner_normals
    mats, gen = s.materials, s.generated
    for _ in range(times):
        n = len(pos)
        e = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
        uniq, inv = np.unique(e[:, 0] * n + e[:, 1], return_inverse=True)
        mid = 0.5 * (pos[uniq // n] + pos[uniq % n])
        m = n + inv.reshape(3, -1).T  # midpoints of edges 01, 12, 20
        a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
        m01, m12, m20 = m[:, 0], m[:, 1], m[:, 2]
        tri = np.concatenate(
            [
                np.column_stack([a, m01, m20]),
                np.column_stack([m01, b, m12]),
                np.column_stack([m20, m12, c]),
                np.column_stack([m01, m12, m20]),
            ]
        )
        pos = np.vstack([pos, mid])
        uv, nrm = _split_corners(uv), _split_corners(nrm)
        mats, gen = np.tile(mats, 4), np.tile(gen, 4)
    surface = SurfaceMesh(
        pos, tri.astype(np.int32), uv, nrm, mats, gen, s.material_names, s.material_set
    )
    return PreparedMesh(
        id=f"{prepared.id}-refined{times}",
        surface=surface,
        volume=prepared.volume,
        bounds=prepared.bounds,
        hulls=prepared.hulls,
    )
