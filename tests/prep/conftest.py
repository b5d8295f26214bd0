"""Shared fixtures for the mesh-preparation tests: cached raw and prepared meshes."""

from __future__ import annotations

from functools import cache

from cleave.prep import DecomposeParams, PreparedMesh, PrepareParams, RawMesh, load_mesh
from cleave.prep import prepare_mesh as _prepare
from tests.conftest import mesh_path

#: A cheap decomposition for most tests; the default one runs on the bunny only.
CHEAP = PrepareParams(decomposition=DecomposeParams(max_pieces=8, tolerance=0.25))

CLOSED = ["cow", "fandisk", "homer", "rocker-arm", "cheburashka", "spot"]
REPAIRED = ["stanford-bunny", "teapot", "suzanne", "beetle"]
FLAT = ["woody", "alligator"]
PREPARED = CLOSED + REPAIRED


def mesh_bytes(name: str) -> bytes:
    """The bytes of a shared test mesh (skips when absent)."""
    return mesh_path(f"{name}.obj").read_bytes()


@cache
def raw(name: str) -> RawMesh:
    """The imported (welded) shared mesh."""
    return load_mesh(mesh_bytes(name), f"{name}.obj")


@cache
def prepared(name: str) -> PreparedMesh:
    """The shared mesh prepared with the cheap decomposition."""
    return _prepare(mesh_bytes(name), f"{name}.obj", CHEAP)
