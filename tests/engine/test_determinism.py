"""An ID names bytes forever: a fracture with a freshly generated pattern, with the
pattern read back from its file, and with the pattern loaded from a reopened store gives
byte-identical GLBs; so does another process."""

from __future__ import annotations

import hashlib
import subprocess
import sys
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from cleave.api.sample import SAMPLE_FILENAME, sample_obj
from cleave.engine import FractureRequest, fracture, result_id
from cleave.prep import prepare_mesh
from cleave.prep.model import PreparedMesh
from cleave.store import open_store
from cleave_patterns import Pattern, build, from_bytes, to_bytes

IMPACT = (0.3, 0.2, 0.9)


@cache
def _rock() -> PreparedMesh:
    return prepare_mesh(sample_obj(), SAMPLE_FILENAME)


def _glb(pattern: Pattern, radius: float | None = None) -> bytes:
    return fracture(_rock(), pattern, FractureRequest(IMPACT, None, radius, None, 3)).to_glb()


@pytest.mark.parametrize("name", ["uniform-64", "glass", "splinters"])
def test_generated_file_and_store_patterns_fracture_to_the_same_bytes(
    name: str, tmp_path: Path
) -> None:
    generated = build(name)
    data = to_bytes(generated)
    loaded = from_bytes(data)
    assert loaded.id == generated.id
    assert np.array_equal(loaded.cells.face_neighbors, generated.cells.face_neighbors)
    assert (generated.cells.face_neighbors < -1).any()  # region planes are told apart
    store = open_store(str(tmp_path / "store"))
    store.put("patterns", generated.id, data, {"name": name})
    reopened = from_bytes(open_store(str(tmp_path / "store")).get("patterns", generated.id))
    for radius in (None, 0.6):
        want = _glb(generated, radius)
        assert _glb(loaded, radius) == want
        assert _glb(reopened, radius) == want


def test_another_process_makes_the_same_bytes() -> None:
    script = (
        "import hashlib, sys\n"
        "from tests.engine.test_determinism import _glb\n"
        "from cleave_patterns import build\n"
        "sys.stdout.write(hashlib.sha256(_glb(build('uniform-64'))).hexdigest())\n"
    )
    root = Path(__file__).resolve().parents[2]
    out = subprocess.run(
        [sys.executable, "-c", script], cwd=root, capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout == hashlib.sha256(_glb(build("uniform-64"))).hexdigest()


def test_one_result_id_scheme_known_before_the_fracture() -> None:
    """The engine stamps the ID the service computes beforehand (``result_id``); fragment
    IDs follow from it, and any change to the request changes it."""
    pattern = build("uniform-64")
    request = FractureRequest(IMPACT, None, None, None, 3)
    result = fracture(_rock(), pattern, request)
    want = result_id(_rock().id, pattern.id, request)
    assert result.id == want and want.startswith("res_") and len(want) == 36
    assert all(f.id.startswith("frg_") for f in result.fragments)
    assert result_id(_rock().id, pattern.id, FractureRequest(IMPACT, None, None, None, 4)) != want
    assert result_id(_rock().id, pattern.id, FractureRequest(list(IMPACT), seed=3)) == want
