"""Shared test fixtures: where the real test meshes are."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
MESHES = REPO.parent / "shared" / "meshes"


@pytest.fixture(scope="session")
def meshes_dir() -> Path:
    """``../shared/meshes`` beside the checkout (tests skip when it is absent)."""
    if not MESHES.is_dir():
        pytest.skip(f"real test meshes not found at {MESHES}")
    return MESHES


def mesh_path(name: str) -> Path:
    """Path of a shared test mesh, skipping the test when it is absent."""
    path = MESHES / name
    if not path.is_file():
        pytest.skip(f"test mesh {name} not found in {MESHES}")
    return path


# CI runs property tests on a fixed, reproducible set of examples; local runs explore.
from hypothesis import settings as _hypothesis_settings  # noqa: E402

_hypothesis_settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    _hypothesis_settings.load_profile("ci")
