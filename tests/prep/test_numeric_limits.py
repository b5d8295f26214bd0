"""Numeric robustness of preparation: coordinate range, the grid's cell cap at any
scale, OBJ text encodings, defensive header parsing."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cleave.errors import MeshError, MeshFormatError, PatternFormatError
from cleave.parsing import parse_input, parse_input_as, safe_reason
from cleave.prep.accel import MAX_CELLS, build_grid, grid_dims
from cleave.prep.limits import (
    MAX_COORDINATE,
    MIN_EXTENT,
    check_coordinates,
    estimate_triangles,
    obj_as_utf8,
)

TETRA_T = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


def tetra(size: float, offset: float = 0.0) -> np.ndarray:
    return np.array([[0, 0, 0], [size, 0, 0], [0, size, 0], [0, 0, size]], float) + offset


@pytest.mark.parametrize("size", [1e-200, 1e-30, 1e-6, 1.0, 1e8, 1e300])
def test_grid_dims_keep_the_cap_at_any_scale(size: float) -> None:
    rng = np.random.default_rng(0)
    corners = rng.random((5000, 3, 3)) * size * 1e-3  # many tiny triangles
    dims = grid_dims(corners, np.array([size, size, size]))
    assert 1 <= int(np.prod(dims)) <= MAX_CELLS
    assert np.all(dims <= 1024)


def test_grid_dims_are_scale_invariant() -> None:
    rng = np.random.default_rng(1)
    corners = rng.random((300, 3, 3))
    box = np.array([1.0, 0.5, 0.25])
    base = grid_dims(corners, box)
    for factor in (1e-200, 1e-9, 1e9, 1e200):
        assert np.array_equal(grid_dims(corners * factor, box * factor), base)


def test_grid_of_a_degenerate_box() -> None:
    assert np.array_equal(grid_dims(np.zeros((4, 3, 3)), np.zeros(3)), [1, 1, 1])
    grid = build_grid(tetra(1e-200), TETRA_T)  # used to ask for 1024^3 cells
    assert int(np.prod(grid.dims)) <= MAX_CELLS


@pytest.mark.parametrize(
    ("points", "message"),
    [
        (tetra(1e-200), "below the supported minimum"),
        (tetra(MIN_EXTENT / 2), "below the supported minimum"),
        (tetra(1e308), "beyond the supported range"),
        (tetra(1.0, offset=2 * MAX_COORDINATE), "beyond the supported range"),
        (tetra(1e-3, offset=1e8), "re-centre"),
        (np.array([[0, 0, np.nan]] * 4), "NaN or infinity"),
        (np.array([[0, 0, np.inf]] * 4), "NaN or infinity"),
    ],
)
def test_coordinates_the_arithmetic_cannot_take_are_refused(
    points: np.ndarray, message: str
) -> None:
    with pytest.raises(MeshError, match=message):
        check_coordinates(points)


@pytest.mark.parametrize("points", [tetra(1.0), tetra(MIN_EXTENT), tetra(1e6, offset=-5e8)])
def test_ordinary_coordinates_pass(points: np.ndarray) -> None:
    check_coordinates(points)


OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n# pierre taillée\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"


@pytest.mark.parametrize(
    "encoding", ["utf-8", "utf-8-sig", "latin-1", "cp1252", "utf-16", "utf-16-le", "utf-16-be"]
)
def test_obj_text_in_any_common_encoding_becomes_utf8(encoding: str) -> None:
    data = OBJ.encode(encoding)
    assert obj_as_utf8(data) == OBJ.encode("utf-8")
    assert estimate_triangles(data, "obj") == 4


def test_utf8_obj_bytes_are_kept() -> None:
    data = OBJ.encode("utf-8")
    assert obj_as_utf8(data) is data


def test_broken_utf16_is_a_format_error() -> None:
    with pytest.raises(MeshFormatError, match="UTF-16"):
        obj_as_utf8(b"\xff\xfev\x00 \x00\x00\xd8")  # a lone surrogate


@pytest.mark.parametrize(
    "doc",
    [
        {"meshes": [{"primitives": "abc"}]},
        {"meshes": [1, None, "x"]},
        {"meshes": {"a": 1}},
        {"accessors": [1], "meshes": [{"primitives": [{"indices": 0}]}]},
        {"accessors": [{"count": "9"}], "meshes": [{"primitives": [{"indices": 0}]}]},
        {"accessors": [{"count": 9}], "meshes": [{"primitives": [{"indices": True}]}]},
        {"accessors": {"0": 1}, "meshes": [{"primitives": [{"indices": 0}]}]},
    ],
)
def test_gltf_estimate_ignores_wrong_typed_members(doc: object) -> None:
    assert estimate_triangles(json.dumps(doc).encode(), "gltf") == 0


def test_gltf_estimate_counts_and_refuses_deep_nesting() -> None:
    doc = {"accessors": [{"count": 9}], "meshes": [{"primitives": [{"indices": 0}]}]}
    assert estimate_triangles(json.dumps(doc).encode(), "gltf") == 3
    with pytest.raises(MeshFormatError, match="nested too deeply"):
        estimate_triangles(b"[" * 100_000, "gltf")


def test_parse_input_names_the_input_and_hides_paths() -> None:
    def parser(_: bytes) -> None:
        raise KeyError("/srv/app/site-packages/parser/module.py: bad key")

    with pytest.raises(MeshFormatError) as info:
        parse_input("OBJ file", parser, b"")
    text = str(info.value)
    assert text.startswith("malformed OBJ file: ") and "/srv" not in text and ".py" not in text
    with pytest.raises(PatternFormatError, match="malformed pattern file"):
        parse_input_as(PatternFormatError, "pattern file", parser, b"")
    assert "chardet" not in safe_reason(ModuleNotFoundError("No module named 'chardet'"))
    with pytest.raises(MeshError, match="as it was"):  # domain errors pass unchanged
        parse_input("x", lambda: (_ for _ in ()).throw(MeshError("as it was")))


def _stacked_sheets(count: int) -> tuple[np.ndarray, np.ndarray]:
    """``count`` closed thin boxes stacked along x, each spanning the whole (y, z) box."""
    from trimesh.creation import box

    positions, triangles = [], []
    for i in range(count):
        b = box(extents=(0.5 / count, 1.0, 1.0))
        positions.append(np.asarray(b.vertices) + np.array([i / count, 0.0, 0.0]))
        triangles.append(np.asarray(b.faces) + 8 * i)
    return np.concatenate(positions), np.concatenate(triangles)


def test_grid_entries_are_budgeted_before_allocation(monkeypatch: pytest.MonkeyPatch) -> None:
    import cleave.prep.accel as accel

    rng = np.random.default_rng(2)
    tiny = rng.random((3000, 1, 3)) + rng.random((3000, 3, 3)) * 1e-3
    big = np.array([[[0, 0, 0], [1, 1, 0], [1, 1, 1]], [[1, 0, 0], [0, 1, 1], [0, 0, 1]]])
    corners = np.concatenate([tiny, np.repeat(big, 5, axis=0)])
    p, t = corners.reshape(-1, 3), np.arange(len(corners) * 3).reshape(-1, 3)
    full = build_grid(p, t)
    monkeypatch.setattr(accel, "MAX_ENTRIES", 200)
    small = accel.build_grid(p, t)
    assert len(small.items) <= max(200, len(t)) < len(full.items)
    lo, hi = np.array([0.1, 0.2, 0.2]), np.array([0.3, 0.4, 0.4])
    assert set(full.query_box(lo, hi)) <= set(small.query_box(lo, hi))  # still a superset


def test_inside_test_grid_is_budgeted(monkeypatch: pytest.MonkeyPatch) -> None:
    import cleave.prep.nesting as nesting

    p, t = _stacked_sheets(40)
    q = np.array([[0.0, 0.13, 0.07], [0.5 / 40, 0.13, 0.07], [2.0, 0.13, 0.07]])
    expected = nesting.inside_closed(p, t, q)
    assert expected.tolist() == [True, False, False]
    monkeypatch.setattr(nesting, "_MAX_ENTRIES", 100)
    _, items, *_ = nesting._yz_grid(p, t)
    assert len(items) <= max(100, len(t))
    assert nesting.inside_closed(p, t, q).tolist() == expected.tolist()


def test_gltf_json_with_too_many_values_is_refused_before_parsing() -> None:
    from cleave.errors import MeshLimitError
    from cleave.prep.limits import MAX_GLTF_JSON_VALUES

    doc = b'{"extras": [' + b"0," * MAX_GLTF_JSON_VALUES + b"0]}"
    with pytest.raises(MeshLimitError, match="values"):
        estimate_triangles(doc, "gltf")
