"""The fast path is the path: a survey of meshes × pattern kinds × seeds × surface
impacts, with the engine's default placement, holds the manifold3d fallback rate at
≤ 1 % and every fallback names its check. Procedural shapes run on every clone; the
shared real meshes join when present (``CLEAVE_MESHES``).

Known: a mesh whose surface crosses itself (the cow; preparation keeps such meshes as
they are) can still send a fracture to the fallback (the cut's cap walk meets the
crossing); that case is checked for a recorded reason and a correct result instead.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

import numpy as np
import pytest
import trimesh

from cleave.api.sample import sample_obj
from cleave.engine import FractureRequest, FractureResult, fracture
from cleave.prep import prepare_mesh
from cleave.prep.model import PreparedMesh
from cleave_patterns import Pattern, build
from tests.conftest import MESHES, mesh_path

KINDS = ("uniform-200", "impact-200", "glass", "splinters", "even-200")
REAL = ("stanford-bunny.obj", "spot.obj", "fandisk.obj", "suzanne.obj")


def _obj(mesh: trimesh.Trimesh) -> bytes:
    return str(trimesh.exchange.obj.export_obj(mesh)).encode()


PROCEDURAL: dict[str, Callable[[], bytes]] = {
    "rock": sample_obj,
    "torus": lambda: _obj(trimesh.creation.torus(1.0, 0.35, 48, 24)),
    "capsule": lambda: _obj(trimesh.creation.capsule(2.0, 0.5, count=(24, 24))),
    "slab": lambda: _obj(trimesh.creation.box((3.0, 1.0, 0.2))),
}


@cache
def _mesh(name: str) -> PreparedMesh:
    if name in PROCEDURAL:
        return prepare_mesh(PROCEDURAL[name](), f"{name}.obj")
    return prepare_mesh((MESHES / name).read_bytes(), name)


@cache
def _pattern(name: str) -> Pattern:
    return build(name)


def _fractures(name: str, rounds: int = 2) -> list[FractureResult]:
    """``rounds`` fractures per kind, each at another surface vertex and seed."""
    mesh = _mesh(name)
    pos = mesh.surface.positions
    rng = np.random.default_rng(len(name))
    out = []
    for kind in KINDS:
        for seed in range(rounds):
            impact = tuple(float(x) for x in pos[rng.integers(len(pos))])
            out.append(
                fracture(mesh, _pattern(kind), FractureRequest(impact, None, None, None, seed))
            )
    return out


def _available() -> list[str]:
    return list(PROCEDURAL) + [m for m in REAL if (MESHES / m).is_file()]


def test_fallback_rate_is_at_most_one_percent() -> None:
    results = [(name, r) for name in _available() for r in _fractures(name)]
    fell = [(name, r.fallback) for name, r in results if r.fallback is not None]
    assert all(f["check"] and f["detail"] for _, f in fell), fell
    assert len(fell) <= 0.01 * len(results), (len(results), fell)
    for name, r in results:  # whole results: the fragments' volumes add up to the mesh
        assert sum(f.volume for f in r.fragments) == pytest.approx(_mesh(name).volume, rel=1e-6)


def test_a_self_crossing_mesh_falls_back_with_a_reason_and_a_right_result() -> None:
    mesh_path("cow.obj")  # skips (and is counted) without the real meshes
    mesh = _mesh("cow.obj")
    for r in _fractures("cow.obj", rounds=1):
        total = sum(f.volume for f in r.fragments)
        assert total == pytest.approx(mesh.volume, rel=1e-6)
        if r.fallback is not None:
            assert r.fallback["check"] in {"cap-walk", "remainder-walk", "triangulation"}
            assert r.summary()["fallback"] == r.fallback
            assert r.summary()["kernel"] == "manifold"
