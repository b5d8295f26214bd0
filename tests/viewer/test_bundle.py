"""The committed viewer bundle (service/cleave/api/static/viewer) is what viewer/build.mjs
makes from the sources and the lock file today, byte for byte."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from tests.viewer.conftest import REPO

VIEWER = REPO / "viewer"
STATIC = REPO / "service" / "cleave" / "api" / "static" / "viewer"


def test_the_committed_bundle_is_built_from_the_sources(tmp_path: Path) -> None:
    node = shutil.which("node")
    if node is None or not (VIEWER / "node_modules" / "esbuild").is_dir():
        pytest.fail("viewer/node_modules is missing: run `make test-setup` (npm ci in viewer/)")
    done = subprocess.run(
        [node, "build.mjs", str(tmp_path)], cwd=VIEWER, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stdout + done.stderr
    built = sorted(p.name for p in tmp_path.iterdir())
    assert built == sorted(p.name for p in STATIC.iterdir())
    stale = [
        name for name in built if (tmp_path / name).read_bytes() != (STATIC / name).read_bytes()
    ]
    assert not stale, f"{stale} differ from a fresh build: run `make viewer-build` and commit"
