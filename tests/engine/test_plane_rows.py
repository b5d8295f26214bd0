"""The cut's per-pattern plane topology: cached per pattern, the same as computed afresh."""

from __future__ import annotations

import dataclasses

import numpy as np

import cleave_patterns
from cleave.engine.cut import fast as kernel_fast
from cleave.engine.placement.align import Alignment
from cleave.engine.placement.cells import align_cells


def _alignment(spin: float) -> Alignment:
    c, s = np.cos(spin), np.sin(spin)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return Alignment(origin=np.array([0.1, -0.2, 0.3]), rotation=rot, scale=0.7, spin=spin)


def test_cached_plane_rows_give_what_a_fresh_computation_gives() -> None:
    pattern = cleave_patterns.build("uniform-64")
    ref = np.array([0.05, 0.0, -0.1])
    for spin in (0.0, 1.3, 2.9):  # several alignments of one pattern share the cache
        cells = align_cells(pattern, _alignment(spin))
        fresh = dataclasses.replace(cells, pattern_cells=None)  # no cache: computed anew
        rn, rd = cells.region_normals, cells.region_offsets - cells.region_normals @ ref
        got = kernel_fast.canonical_planes(cells, rn, rd, ref)
        want = kernel_fast.canonical_planes(fresh, rn, rd, ref)
        for g, w in zip(got, want, strict=True):
            assert np.array_equal(g, w)
        faces = np.arange(0, len(cells.face_neighbors), 3, dtype=np.int64)
        assert np.array_equal(
            kernel_fast._twin_rows(cells, faces), kernel_fast._twin_rows(fresh, faces)
        )
    assert kernel_fast._topology(cells)  # the pattern's entry was kept
