"""The cheap self-intersection screen: real crossings found, touching and repaired meshes clean."""

from __future__ import annotations

import numpy as np
import pytest

from cleave.prep import diagnose
from cleave.prep.intersect import crossing_pairs
from tests.prep.conftest import prepared, raw


def test_two_crossing_triangles_are_found_and_touching_ones_are_not() -> None:
    positions = np.array(
        [[0, 0, 0], [2, 0, 0], [0, 2, 0], [0.5, 0.5, -1], [0.5, 0.5, 1], [1.5, 0.2, 0]],
        dtype=np.float64,
    )
    crossing = crossing_pairs(positions, np.array([[0, 1, 2], [3, 4, 5]]))
    assert crossing is not None and crossing.tolist() == [[0, 1]]
    touching = positions.copy()
    touching[3:, 2] = [0.0, 1.0, 1.0]  # a corner inside the first triangle, the rest above
    found = crossing_pairs(touching, np.array([[0, 1, 2], [3, 4, 5]]))
    assert found is not None and len(found) == 0


@pytest.mark.parametrize(("name", "expected"), [("cow", 71), ("spot", 0), ("fandisk", 0)])
def test_diagnosis_reports_crossings_in_real_meshes(name: str, expected: int) -> None:
    report = diagnose(raw(name))["self_intersections"]
    assert report["checked"] and report["crossing_triangle_pairs"] == expected


def test_cow_crossings_are_reported_in_the_plan() -> None:
    plan = diagnose(raw("cow"))["plan"]
    assert plan[0] == "none: closed 2-manifold, used as is" and "71 triangle pairs cross" in plan[1]


@pytest.mark.parametrize(
    ("name", "raw_crossings"), [("teapot", 151), ("suzanne", 86), ("stanford-bunny", 0)]
)
def test_united_and_filled_meshes_do_not_cross_themselves(name: str, raw_crossings: int) -> None:
    # the teapot's and Suzanne's parts cross each other before union; the bunny only has holes
    assert diagnose(raw(name))["self_intersections"]["crossing_triangle_pairs"] == raw_crossings
    s = prepared(name).surface
    pairs = crossing_pairs(s.positions, s.triangles)
    assert pairs is not None and len(pairs) == 0
