"""Engine test fixtures: prepared real meshes (cached per session) and a validator."""

from __future__ import annotations

import json
import shutil
import subprocess
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from cleave.prep import prepare_mesh
from cleave.prep.model import PreparedMesh
from tests.conftest import REPO, mesh_path

VALIDATOR = REPO / "tools" / "gltf-validator"


@cache
def _prepared(name: str) -> PreparedMesh:
    path = mesh_path(name)
    return prepare_mesh(path.read_bytes(), path.name)


def prepared(name: str) -> PreparedMesh:
    """The prepared shared mesh ``name`` (prepared once per test session)."""
    return _prepared(name)


def covering_scale(pm: PreparedMesh) -> float:
    """A pattern half-size whose (spun) region covers the mesh from its box centre."""
    lo, hi = pm.bounds
    return float(0.75 * np.linalg.norm(hi - lo))


def centre(pm: PreparedMesh) -> list[float]:
    """The centre of the mesh's bounding box."""
    lo, hi = pm.bounds
    return [float(x) for x in 0.5 * (lo + hi)]


@pytest.fixture(scope="session")
def gltf_validate() -> object:
    """A function validating a GLB file with the Khronos glTF-Validator (the project's
    own ``tools/gltf-validator``, installed from its lock file when missing)."""
    node = shutil.which("node")
    npm = shutil.which("npm")
    if node is None or npm is None:
        pytest.skip("node/npm not available for the glTF-Validator")
    if not (VALIDATOR / "node_modules" / "gltf-validator").is_dir():
        subprocess.run(
            [npm, "ci", "--no-audit", "--no-fund", "--silent"], cwd=VALIDATOR, check=True
        )

    def validate(path: Path) -> dict[str, object]:
        proc = subprocess.run(
            [node, str(VALIDATOR / "validate.mjs"), str(path)],
            capture_output=True,
            text=True,
            check=False,
        )
        report: dict[str, object] = json.loads(proc.stdout)
        return report

    return validate
