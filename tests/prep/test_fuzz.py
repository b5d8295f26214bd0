"""Corrupted files never crash preparation: each either prepares or raises a MeshError."""

from __future__ import annotations

import logging

import numpy as np
import pytest
import trimesh

from cleave.errors import MeshError
from cleave.prep import prepare_mesh
from tests.prep.conftest import CHEAP


def _sources() -> dict[str, bytes]:
    box = trimesh.creation.icosphere(subdivisions=1)
    out = {}
    for fmt in ("obj", "stl", "ply", "glb"):
        data = box.export(file_type=fmt)
        out[fmt] = data if isinstance(data, bytes) else data.encode()
    out["stl_ascii"] = box.export(file_type="stl_ascii").encode()
    return out


SOURCES = _sources()


def _mutate(data: bytes, rng: np.random.Generator) -> bytes:
    kind = int(rng.integers(4))
    buf = bytearray(data)
    if kind == 0:  # truncate
        return bytes(buf[: int(rng.integers(len(buf)))])
    if kind == 1:  # flip random bytes
        for i in rng.integers(0, len(buf), size=int(rng.integers(1, 20))):
            buf[int(i)] = int(rng.integers(256))
        return bytes(buf)
    if kind == 2:  # overwrite a run with garbage
        start = int(rng.integers(len(buf)))
        length = int(rng.integers(1, 64))
        buf[start : start + length] = rng.integers(0, 256, size=length, dtype=np.uint8).tobytes()
        return bytes(buf)
    cut = int(rng.integers(len(buf)))  # duplicate a slice
    return bytes(buf[:cut] + buf[cut // 2 :])


@pytest.mark.parametrize("fmt", sorted(SOURCES))
def test_mutated_files_prepare_or_raise_a_mesh_error(
    fmt: str, caplog: pytest.LogCaptureFixture
) -> None:
    rng = np.random.default_rng(len(fmt) * 7919)
    name = "a.stl" if fmt == "stl_ascii" else f"a.{fmt}"
    outcomes = {"prepared": 0, "refused": 0}
    caplog.set_level(logging.DEBUG)
    for _ in range(60):
        data = _mutate(SOURCES[fmt], rng)
        try:
            prepared = prepare_mesh(data, name, CHEAP)
        except MeshError as exc:
            message = str(exc)
            assert message and "\n" not in message and len(message) < 400
            outcomes["refused"] += 1
        else:
            assert prepared.volume > 0 and prepared.surface.triangle_count >= 4
            outcomes["prepared"] += 1
    assert outcomes["refused"] > 0
    # trimesh's own warnings (some with tracebacks) are kept off the user's terminal
    assert not [r for r in caplog.records if r.name.startswith("trimesh")]
