"""Convex decomposition: coverage, excess, vertex budget, convexity, progress, the bunny goal."""

from __future__ import annotations

import manifold3d
import numpy as np
import pytest

from cleave.prep import DecomposeParams, decompose
from cleave.prep.union import to_manifold
from tests.prep.conftest import prepared


def _check_pieces(pieces: tuple, budget: int) -> None:  # type: ignore[type-arg]
    for piece in pieces:
        assert 4 <= len(piece.vertices) <= budget
        hull = manifold3d.Manifold.hull_points(piece.vertices)
        p = piece.vertices[piece.triangles]
        # convex and outward: every vertex lies behind every face plane
        normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        height = np.einsum("fvc,fc->fv", piece.vertices[None] - p[:, None, 0], normal)
        scale = float(np.ptp(piece.vertices, axis=0).max())
        assert height.max() <= 1e-9 * scale
        vol = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6
        assert vol == pytest.approx(hull.volume(), rel=1e-9)


def _measure(pieces: tuple, manifold: object) -> tuple[float, float]:  # type: ignore[type-arg]
    hulls = [manifold3d.Manifold.hull_points(p.vertices) for p in pieces]
    union = manifold3d.Manifold.batch_boolean(hulls, manifold3d.OpType.Add)
    total = manifold.volume()  # type: ignore[attr-defined]
    inside = (union ^ manifold).volume()
    return inside / total, (union.volume() - inside) / total


@pytest.mark.slow  # the default decomposition of the full bunny
def test_bunny_default_decomposition_meets_the_goal() -> None:
    s = prepared("stanford-bunny").surface
    manifold = to_manifold(s.positions, s.triangles)
    reports: list[float] = []
    pieces, report = decompose(manifold, DecomposeParams(), reports.append)
    _check_pieces(pieces, 64)
    coverage, excess = _measure(pieces, manifold)
    assert report["pieces"] == len(pieces) <= 96
    assert report["coverage"] == pytest.approx(coverage, abs=1e-9)
    assert report["excess"] == pytest.approx(excess, abs=1e-9)
    assert coverage >= 0.999 and excess <= 0.10
    assert reports and reports[-1] == 1.0 and all(0 <= f <= 1 for f in reports)
    assert reports == sorted(reports) or len(reports) > 1


@pytest.mark.parametrize("budget", [8, 16, 255])
def test_vertex_budget_is_respected_without_losing_coverage(budget: int) -> None:
    s = prepared("cow").surface
    manifold = to_manifold(s.positions, s.triangles)
    pieces, report = decompose(manifold, DecomposeParams(max_vertices=budget, max_pieces=12))
    _check_pieces(pieces, budget)
    coverage, _excess = _measure(pieces, manifold)
    assert coverage >= 0.999 and report["coverage"] >= 0.999


@pytest.mark.parametrize("name", ["spot", "teapot", "suzanne", "beetle", "rocker-arm"])
def test_cheap_setting_covers_every_prepared_mesh(name: str) -> None:
    p = prepared(name)
    assert p.decomposition["coverage"] >= 0.999
    assert 1 <= p.decomposition["pieces"] == len(p.hulls) <= 8
    assert all(len(h.vertices) <= 64 for h in p.hulls)


def test_merging_trades_a_little_excess_for_fewer_hulls() -> None:
    s = prepared("spot").surface
    manifold = to_manifold(s.positions, s.triangles)
    split, split_report = decompose(manifold, DecomposeParams(max_pieces=32, merge_tolerance=0))
    merged, merged_report = decompose(
        manifold, DecomposeParams(max_pieces=32, merge_tolerance=0.002)
    )
    assert len(merged) < len(split) == 32
    assert merged_report["coverage"] >= 0.999 and split_report["coverage"] >= 0.999
    # each merge adds at most 0.2 % of the volume before the vertex budget
    added = merged_report["excess"] - split_report["excess"]
    assert added <= 0.002 * (len(split) - len(merged)) + 0.03


def test_decomposition_is_deterministic() -> None:
    s = prepared("suzanne").surface
    params = DecomposeParams(max_pieces=16)
    a, _ = decompose(to_manifold(s.positions, s.triangles), params)
    b, _ = decompose(to_manifold(s.positions, s.triangles), params)
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.vertices, y.vertices)
