"""The prepared-mesh artifact: round trip, determinism, ID, integrity, atomic write, speed."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from cleave.errors import MeshFormatError
from cleave.prep import (
    FORMAT_VERSION,
    DecomposeParams,
    PrepareParams,
    from_bytes,
    mesh_id,
    prepare_mesh,
    read_artifact,
    to_bytes,
    write_artifact,
)
from cleave.prep.artifact import MAGIC
from tests.prep.conftest import CHEAP, mesh_bytes, prepared


def test_round_trip_keeps_every_array_and_report() -> None:
    p = prepared("spot")
    q = from_bytes(to_bytes(p))
    assert q.id == p.id and q.volume == p.volume and q.repairs == p.repairs
    for field in ("positions", "triangles", "corner_normals", "materials", "generated"):
        np.testing.assert_array_equal(getattr(q.surface, field), getattr(p.surface, field))
    assert q.surface.corner_uvs is not None and p.surface.corner_uvs is not None
    np.testing.assert_array_equal(q.surface.corner_uvs, p.surface.corner_uvs)
    assert q.surface.material_names == p.surface.material_names
    assert len(q.hulls) == len(p.hulls)
    for a, b in zip(q.hulls, p.hulls, strict=True):
        np.testing.assert_array_equal(a.vertices, b.vertices)
        np.testing.assert_array_equal(a.triangles, b.triangles)
    assert q.grid is not None and p.grid is not None
    np.testing.assert_array_equal(q.grid.items, p.grid.items)
    assert q.diagnosis == p.diagnosis
    assert q.decomposition["coverage"] == p.decomposition["coverage"]
    assert "seconds" not in q.decomposition and "seconds" in p.decomposition
    assert to_bytes(q) == to_bytes(p)


def test_same_bytes_and_params_give_the_same_artifact_and_id() -> None:
    data = mesh_bytes("teapot")
    a = prepare_mesh(data, "teapot.obj", CHEAP)
    b = prepare_mesh(data, "other-name.obj", CHEAP)
    assert a.id == b.id and to_bytes(a) == to_bytes(b)
    other = PrepareParams(decomposition=DecomposeParams(max_pieces=9, tolerance=0.25))
    c = prepare_mesh(data, "teapot.obj", other)
    assert c.id != a.id
    d = prepare_mesh(data + b"\n", "teapot.obj", CHEAP)
    assert d.id != a.id


def test_id_is_a_hash_of_source_params_and_format_version() -> None:
    import hashlib

    p = prepared("cow")
    expected = mesh_id(hashlib.sha256(mesh_bytes("cow")).hexdigest(), CHEAP.to_json())
    assert p.id == expected and p.id.startswith("mesh_") and len(p.id) == 37
    assert p.source["artifact_format_version"] == FORMAT_VERSION


def test_corruption_truncation_and_foreign_files_are_refused(tmp_path: Path) -> None:
    data = bytearray(to_bytes(prepared("cow")))
    flipped = bytearray(data)
    flipped[len(data) // 2] ^= 0xFF
    with pytest.raises(MeshFormatError, match="checksum mismatch"):
        from_bytes(bytes(flipped))
    with pytest.raises(MeshFormatError, match="truncated"):
        from_bytes(bytes(data[:-1000]))
    with pytest.raises(MeshFormatError, match="bad magic"):
        from_bytes(b"XXXXXXXX" + bytes(data[8:]))
    newer = bytearray(data)
    newer[8] = 99
    with pytest.raises(MeshFormatError, match="version 99 is not supported"):
        from_bytes(bytes(newer))
    with pytest.raises(MeshFormatError, match="too short"):
        from_bytes(MAGIC)


def test_write_is_atomic_and_leaves_no_temporary_files(tmp_path: Path) -> None:
    target = tmp_path / "cow.cmesh"
    target.write_bytes(b"old")
    write_artifact(prepared("cow"), target)
    assert [p.name for p in tmp_path.iterdir()] == ["cow.cmesh"]
    assert target.stat().st_mode & 0o777 == 0o644
    assert read_artifact(target).id == prepared("cow").id


def test_bunny_artifact_loads_in_under_50_ms(tmp_path: Path) -> None:
    target = write_artifact(prepared("stanford-bunny"), tmp_path / "bunny.cmesh")
    best = np.inf
    for _ in range(5):
        t = time.perf_counter()
        loaded = read_artifact(target)
        best = min(best, time.perf_counter() - t)
    assert loaded.surface.triangle_count == prepared("stanford-bunny").surface.triangle_count
    assert best < 0.050
