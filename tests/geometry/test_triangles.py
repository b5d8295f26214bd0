"""Row-wise triangle helpers: the same numbers as numpy's own, the volume of known solids."""

from __future__ import annotations

import numpy as np

from cleave_geometry import cube
from cleave_geometry._triangle_kernel import triangle_normal
from cleave_geometry.triangles import corner_volume, cross, enclosed_volume, enclosed_volumes


def test_cross_is_bitwise_numpy_cross() -> None:
    rng = np.random.default_rng(7)
    a = rng.normal(size=(5000, 3)) * 10.0 ** rng.integers(-8, 8, (5000, 1))
    b = rng.normal(size=(5000, 3))
    assert np.array_equal(cross(a, b), np.cross(a, b))
    assert np.array_equal(cross(a[:1], b[:1]), np.cross(a[:1], b[:1]))


def test_enclosed_volume_of_a_cube_and_a_tetrahedron() -> None:
    box = cube(0.5)
    tris = np.array(
        [[f[0], f[i], f[i + 1]] for f in box.faces for i in range(1, len(f) - 1)],
        dtype=np.int64,
    )
    assert abs(enclosed_volume(box.vertices, tris) - 1.0) < 1e-12
    tet = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]) + 5.0
    faces = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    assert abs(enclosed_volume(tet, faces) - 1 / 6) < 1e-12
    assert corner_volume(tet[faces]) == enclosed_volume(tet, faces)
    assert abs(enclosed_volume(tet, faces[:, ::-1]) + 1 / 6) < 1e-12


def test_enclosed_volumes_are_each_meshs_own() -> None:
    rng = np.random.default_rng(11)
    meshes = []
    for n in (4, 9, 30, 1):
        pts = rng.normal(size=(n + 3, 3))
        meshes.append((pts, rng.integers(0, n + 3, (n, 3))))
    assert enclosed_volumes(meshes) == [enclosed_volume(p, t) for p, t in meshes]
    assert enclosed_volumes([]) == []
    # int32 triangles, and positions of mixed precision (computed in the wider one)
    mixed = [
        (p.astype(np.float32) if i % 2 else p, t.astype(np.int32))
        for i, (p, t) in enumerate(meshes)
    ]
    wide = [enclosed_volume(p.astype(np.float64), t) for p, t in mixed]
    assert enclosed_volumes(mixed) == wide


def test_the_compiled_triangle_normal_is_the_edges_cross_product() -> None:
    rng = np.random.default_rng(13)
    p = rng.normal(size=(30, 3))
    for a, b, c in rng.integers(0, 30, (50, 3)).tolist():
        got = np.array(triangle_normal(p, a, b, c))
        assert np.array_equal(got, cross(p[b] - p[a], p[c] - p[a]))
