"""A real physics engine loads the GLB: Rapier (``tools/physics-check``, pinned npm package)
builds a dynamic body for every ``OMI_physics_body`` node with its convex shapes and the
file's mass properties, and simulates it at 60 Hz.

Two scenarios on several fractures (procedural shapes, and the bunny when the shared
meshes are there, full and local), every fragment spawned with zero velocity:

* no gravity, 2 s: no fragment moves more than 1 % of the mesh size — the fragments'
  compound shapes (cell ∩ the source's convex pieces) never interpenetrate, so there is
  no "spawn explosion";
* gravity onto a fixed floor just below the mesh, 4 s at 240 Hz: no fragment falls
  through the floor (every centre of mass stays above it, no shape dips more than 10 % of
  the mesh size into it) and the pile comes to rest (its kinetic energy below 1e-3 of
  its weight times the mesh size). Rapier lets the smallest crumbs under a pile sink a
  few per cent into the floor, deeper at 60 Hz (some then fall through), and lets some
  of them spin: hence the energy (what the crumbs carry is nothing) rather than every
  body's speed.

And compound bodies (two exact convex shapes per fragment) stay put as well.

The checker loads every file at ``WORLD_SIZE`` (its ``--scale``): Rapier's collision
tolerances are absolute (about a millimetre), and between convex shapes a few centimetres
across its narrow phase reports deep bogus penetrations for shapes a gap apart (checked
against manifold3d's exact gap); game objects are metres. Cleave's own shapes are inset
by a skin of 1e-4 of their size, so no two fragments' shapes touch exactly.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import subprocess
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import trimesh

import cleave_patterns
from cleave.engine import FractureOptions, FractureRequest, fracture
from cleave.engine.model import FractureResult
from cleave.prep import prepare_mesh
from cleave.prep.model import ConvexPiece, PreparedMesh
from cleave_patterns import Pattern, PatternSpec
from tests.conftest import REPO
from tests.engine.conftest import prepared

CHECK = REPO / "tools" / "physics-check"
HZ = 60
#: The fall onto the floor runs at this rate (see the module notes).
FALL_HZ = 240
#: Every mesh is simulated this large (world units, metres for Rapier).
WORLD_SIZE = 10.0
#: Typical fragment size for Rapier's length-based tolerances, as a fraction of the mesh.
LENGTH_UNIT = 0.2
#: The floor's top lies this fraction of the mesh size below the mesh.
FLOOR_GAP = 1e-3


@dataclass(frozen=True)
class Case:
    """A fracture to load into the engine."""

    mesh: Callable[[], PreparedMesh]
    pattern: Callable[[], Pattern]
    impact: tuple[float, float, float]
    #: tiny islands merge into a neighbour (a non-convex fragment) unless this is zero
    min_volume: float = 1e-5
    radius: float | None = None


def _uniform(cells: int) -> Callable[[], Pattern]:
    """A uniform pattern of ``cells`` cells (few, so that the simulation stays quick)."""
    return lambda: cleave_patterns.generate(PatternSpec.create("uniform", cells, 1, "cube"))


def _procedural(mesh: trimesh.Trimesh, name: str) -> PreparedMesh:
    obj = mesh.export(file_type="obj")
    assert isinstance(obj, str)
    return prepare_mesh(obj.encode(), f"{name}.obj")


CASES = {
    # convex pieces of a box, none merged: each fragment's shape is the fragment
    "box": Case(
        lambda: _procedural(trimesh.creation.box((1.0, 0.6, 0.4)), "box"),
        _uniform(24),
        (0.1, 0.05, 0.0),
        min_volume=0.0,
    ),
    "sphere": Case(
        lambda: _procedural(trimesh.creation.icosphere(subdivisions=3, radius=0.5), "sphere"),
        _uniform(24),
        (0.1, 0.05, 0.0),
    ),
    # concave: fragments across the hole get several shapes
    "torus": Case(
        lambda: _procedural(trimesh.creation.torus(0.4, 0.15), "torus"),
        _uniform(24),
        (0.1, 0.05, 0.0),
    ),
    "bunny": Case(
        lambda: prepared("stanford-bunny.obj"),
        lambda: cleave_patterns.build("uniform-200"),
        (0.0, 0.1, 0.0),
    ),
    # a local fracture: the remainder's shapes are the pieces outside the broken cells
    "bunny-local": Case(
        lambda: prepared("stanford-bunny.obj"),
        lambda: cleave_patterns.build("uniform-200"),
        (0.0, 0.1, 0.0),
        radius=0.03,
    ),
}


@dataclass(frozen=True)
class Loaded:
    """A fracture written as GLB, with what the engine should find in it."""

    result: FractureResult
    path: Path
    size: float
    bottom: float


Runner = Callable[..., dict[str, Any]]


@pytest.fixture(scope="session")
def physics_check() -> Runner:
    """A function running ``tools/physics-check`` on a GLB (installed from its lock file
    when missing); returns the checker's JSON report."""
    node, npm = shutil.which("node"), shutil.which("npm")
    if node is None or npm is None:
        pytest.skip("node/npm not available for the physics check")
    if not (CHECK / "node_modules" / "@dimforge" / "rapier3d-compat").is_dir():
        subprocess.run([npm, "ci", "--no-audit", "--no-fund", "--silent"], cwd=CHECK, check=True)

    def run(path: Path, **options: object) -> dict[str, Any]:
        # Liftoff only: V8 would spend seconds optimising Rapier's WebAssembly for runs this
        # short (the results are the same, WebAssembly being deterministic)
        args = [node, "--liftoff-only", str(CHECK / "check.mjs"), str(path)]
        for key, value in options.items():
            args += [f"--{key.replace('_', '-')}", str(value)]
        proc = subprocess.run(args, capture_output=True, text=True, check=False)
        assert proc.returncode == 0, proc.stderr
        report: dict[str, Any] = json.loads(proc.stdout)
        return report

    return run


@pytest.fixture(scope="session")
def loaded(tmp_path_factory: pytest.TempPathFactory) -> Callable[[str], Loaded]:
    """Case name -> its fracture (zero velocities) written as GLB, made once."""
    made: dict[str, Loaded] = {}
    folder = tmp_path_factory.mktemp("physics")

    def get(name: str) -> Loaded:
        if name not in made:
            case = CASES[name]
            pm = case.mesh()
            pattern = case.pattern()
            options = FractureOptions(speed=0.0, min_volume=case.min_volume)
            r = fracture(
                pm, pattern, FractureRequest(list(case.impact), radius=case.radius, options=options)
            )
            path = folder / f"{name}.glb"
            path.write_bytes(r.to_glb())
            lo, hi = pm.bounds
            made[name] = Loaded(r, path, float(np.max(hi - lo)), float(lo[1]))
        return made[name]

    return get


@pytest.fixture(scope="session")
def simulate(physics_check: Runner, loaded: Callable[[str], Loaded]) -> Callable[..., Any]:
    """(case, scenario) -> (Loaded, report), each simulation run once."""
    runs: dict[tuple[str, str], tuple[Loaded, dict[str, Any]]] = {}

    def get(name: str, scenario: str) -> tuple[Loaded, dict[str, Any]]:
        key = (name, scenario)
        if key not in runs:
            case = loaded(name)
            common = {
                "hz": HZ,
                "length_unit": LENGTH_UNIT * case.size,
                "scale": WORLD_SIZE / case.size,
            }
            if scenario == "still":
                options = {"gravity": 0, "seconds": 2, **common}
            else:
                floor = case.bottom - FLOOR_GAP * case.size
                # gravity scaled with the world, so that time runs as for the file's size
                gravity = 9.81 * WORLD_SIZE / case.size
                fall = {"gravity": gravity, "seconds": 4, "floor": floor, "hz": FALL_HZ}
                options = {**common, **fall}
            runs[key] = case, physics_check(case.path, **options)
        return runs[key]

    return get


@pytest.mark.parametrize("name", sorted(CASES))
def test_rapier_builds_every_fragment_with_its_shapes_and_mass(simulate: Any, name: str) -> None:
    case, report = simulate(name, "still")
    frags = case.result.fragments
    assert report["bodies"] == len(frags)
    assert report["colliders"] == sum(len(f.hulls) for f in frags) > 0
    assert report["rehulled"] == 0  # every shape mesh is a valid convex mesh for Rapier
    total = sum(f.mass for f in frags)
    assert report["mass"] == pytest.approx(total, rel=1e-5)  # the file's mass, not density
    # the bodies sit where the mesh was (shapes inset by Cleave's skin of their own size)
    lo, hi = np.array(report["bounds"]["lo"]), np.array(report["bounds"]["hi"])
    # (a local fracture's remainder keeps the prepared hulls, which stand out a little)
    assert float(np.max(hi - lo)) == pytest.approx(case.size, rel=1e-2)


@pytest.mark.parametrize("name", sorted(CASES))
def test_without_gravity_no_fragment_moves(simulate: Any, name: str) -> None:
    case, report = simulate(name, "still")
    assert report["steps"] == 2 * HZ
    assert report["max_displacement"] <= 0.01 * case.size, report


@pytest.mark.parametrize("name", sorted(CASES))
def test_under_gravity_fragments_land_on_the_floor_and_rest(simulate: Any, name: str) -> None:
    case, report = simulate(name, "fall")
    floor = case.bottom - FLOOR_GAP * case.size
    assert report["steps"] == 4 * FALL_HZ
    # nothing passes through: every centre stays above the floor, no shape dips deep
    assert report["final_min_centre_height"] >= floor, report
    assert report["min_height"] >= floor - 0.1 * case.size, report
    # and the pile is at rest
    assert report["final_energy_ratio"] <= 1e-3, report


def _hull(points: np.ndarray) -> ConvexPiece:
    h = trimesh.convex.convex_hull(points)
    return ConvexPiece(np.asarray(h.vertices, dtype=np.float64), np.asarray(h.faces, np.int32))


def _halves(piece: ConvexPiece, point: np.ndarray, normal: np.ndarray) -> list[ConvexPiece]:
    """The two convex halves of ``piece`` on either side of a plane through ``point``."""
    v = piece.vertices
    side = (v - point) @ normal
    edges = np.unique(np.sort(piece.triangles[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), 1), axis=0)
    a, b = edges[side[edges[:, 0]] * side[edges[:, 1]] < 0].T
    cut = v[a] + (v[b] - v[a]) * (side[a] / (side[a] - side[b]))[:, None]
    return [_hull(np.vstack([v[side <= 0], cut])), _hull(np.vstack([v[side >= 0], cut]))]


def test_compound_bodies_of_exact_pieces_stay_put(
    loaded: Callable[[str], Loaded], physics_check: Runner, tmp_path: Path
) -> None:
    """Two convex shapes per fragment (each box fragment's exact hull cut in half through
    its centre of mass): Rapier builds them as one body each, and nothing moves."""
    case = loaded("box")
    frags = []
    for f in case.result.fragments:
        (piece,) = f.hulls
        halves = _halves(piece, f.center_of_mass, np.array([0.6, 0.0, 0.8]))
        whole = sum(trimesh.Trimesh(h.vertices, h.triangles).volume for h in halves)
        assert whole == pytest.approx(f.volume, rel=1e-3)  # the shape is inset by a skin
        frags.append(dataclasses.replace(f, hulls=tuple(halves)))
    path = tmp_path / "halves.glb"
    path.write_bytes(dataclasses.replace(case.result, fragments=frags).to_glb())
    options = {"gravity": 0, "seconds": 2, "hz": HZ, "scale": WORLD_SIZE / case.size}
    report = physics_check(path, length_unit=LENGTH_UNIT * case.size, **options)
    assert report["bodies"] == len(frags) and report["colliders"] == 2 * len(frags)
    assert report["rehulled"] == 0
    assert report["mass"] == pytest.approx(sum(f.mass for f in frags), rel=1e-5)
    assert report["max_displacement"] <= 0.01 * case.size, report
