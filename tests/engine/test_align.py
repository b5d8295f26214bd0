"""Alignment: pattern frame → mesh frame."""

from __future__ import annotations

import numpy as np
import pytest

from cleave.engine import align
from cleave.engine.placement._align_kernel import squared_distances, triangle_distances
from cleave.engine.placement.align import _nearest, _point_triangle_distance
from cleave.engine.source.inside import inside_mesh
from cleave.engine.source.surface import source_from_prepared
from cleave.errors import FractureError
from tests.engine.conftest import prepared


def test_alignment_maps_the_pattern_frame() -> None:
    pm = prepared("cow.obj")
    a = align(pm.surface, (0.1, 0.2, 0.3), (0, 0, 2), 1.5, 7)
    assert np.allclose(a.direction, [0, 0, 1])
    assert np.allclose(a.rotation.T @ a.rotation, np.eye(3))
    assert np.isclose(np.linalg.det(a.rotation), 1.0)
    assert np.allclose(a.to_mesh(np.zeros((1, 3))), [[0.1, 0.2, 0.3]])
    assert np.allclose(a.to_mesh(np.array([[0, 0, 1.0]])), [[0.1, 0.2, 1.8]])
    b = align(pm.surface, (0.1, 0.2, 0.3), (0, 0, 2), 1.5, 7)
    assert np.array_equal(a.rotation, b.rotation)
    c = align(pm.surface, (0.1, 0.2, 0.3), (0, 0, 2), 1.5, 8)
    assert not np.allclose(a.rotation, c.rotation)  # another seed, another spin
    assert np.allclose(c.direction, a.direction)


def test_default_direction_points_into_the_mesh_and_default_scale() -> None:
    pm = prepared("spot.obj")
    src = source_from_prepared(pm)
    p = pm.surface.positions
    ext = p.max(axis=0) - p.min(axis=0)
    for v in (int(np.argmax(p[:, 0])), int(np.argmin(p[:, 1])), 17):
        a = align(pm.surface, p[v], None, None, 0)
        assert np.isclose(a.scale, 0.5 * ext.max())
        probe = p[v] + 1e-3 * ext.max() * a.direction
        assert inside_mesh(src, probe[None])[0]


@pytest.mark.parametrize(
    ("impact", "direction", "scale", "seed"),
    [
        ((0, 0), None, None, 0),
        ((0, 0, float("nan")), None, None, 0),
        ((0, 0, 0), (0, 0, 0), None, 0),
        ((0, 0, 0), None, -1.0, 0),
        ((0, 0, 0), None, None, -3),
    ],
)
def test_bad_requests_are_refused(
    impact: object, direction: object, scale: object, seed: object
) -> None:
    pm = prepared("cow.obj")
    with pytest.raises(FractureError):
        align(pm.surface, impact, direction, scale, seed)  # type: ignore[arg-type]


def test_compiled_distances_match_the_reference() -> None:
    """The kernel's squared distances are einsum's, bit for bit (the 64 nearest
    centroids must not change with the kernel), and its point-triangle distances agree
    with the reference, at corners, edges, faces and off the surface."""
    rng = np.random.default_rng(3)
    points = rng.normal(size=(5000, 3)) * 10.0 ** rng.integers(-3, 3, (5000, 1))
    for p in (np.zeros(3), rng.normal(size=3), points[17]):
        offset = points - p
        assert np.array_equal(squared_distances(points, p), np.einsum("ij,ij->i", offset, offset))
    tri = np.ascontiguousarray(rng.normal(size=(200, 3, 3)))
    probes = [tri[0, 0], 0.5 * (tri[1, 0] + tri[1, 2]), tri[2].mean(axis=0), rng.normal(size=3)]
    for p in probes:
        fast = triangle_distances(np.ascontiguousarray(p), tri)
        slow = np.array([_point_triangle_distance(p, t) for t in tri])
        assert np.allclose(fast, slow, rtol=1e-12, atol=1e-12)
        assert _nearest(p, tri) == int(np.argmin(slow))
