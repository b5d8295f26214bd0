"""Physics data: mass properties, collision hulls, velocities, bonds."""

from __future__ import annotations

import numpy as np

import cleave_patterns
from cleave.engine import FractureRequest, fracture
from cleave.engine.physics.bodies import collision_hull, initial_velocity, mass_properties
from tests.engine.conftest import centre, covering_scale, prepared


def _box(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    x = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=float)
    v = lo + x * (hi - lo)
    t = np.array(
        [
            [0, 1, 3],
            [0, 3, 2],
            [4, 6, 7],
            [4, 7, 5],
            [0, 4, 5],
            [0, 5, 1],
            [2, 3, 7],
            [2, 7, 6],
            [0, 2, 6],
            [0, 6, 4],
            [1, 5, 7],
            [1, 7, 3],
        ]
    )
    return v, t


def test_mass_properties_of_a_box() -> None:
    lo, hi = np.array([1.0, 2.0, 3.0]), np.array([3.0, 3.0, 7.0])
    v, t = _box(lo, hi)
    mp = mass_properties(v, t, 2.0)
    a, b, c = hi - lo
    m = 2.0 * a * b * c
    assert np.isclose(mp.volume, a * b * c) and np.isclose(mp.mass, m)
    assert np.allclose(mp.center_of_mass, (lo + hi) / 2)
    want = m / 12 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
    assert np.allclose(mp.inertia, want)


def test_hulls_cover_fragments_within_the_budget() -> None:
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(2000, 3))
    for budget in (8, 32, 64, 255):
        h = collision_hull(pts, budget)
        assert h is not None and len(h.vertices) <= budget
        c = h.vertices[h.triangles]
        n = np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
        d = np.einsum("ij,ij->i", n, c[:, 0])
        assert np.all(pts @ n.T <= d + 1e-9 * np.abs(d).max())  # covers, outward faces


def test_fragment_physics_and_bonds() -> None:
    pm = prepared("cow.obj")
    r = fracture(
        pm,
        cleave_patterns.build("uniform-64"),
        FractureRequest(centre(pm), (0, 0, 1), None, covering_scale(pm) / 2, 0),
    )
    ids = {f.id: f for f in r.fragments}
    for f in r.fragments:
        assert np.isclose(f.mass, 1000.0 * f.volume)
        assert np.all(np.linalg.eigvalsh(f.inertia) > 0)
        for hull in f.hulls:
            assert len(hull.vertices) <= 64
        for other, area in f.bonds:
            assert area > 0
            back = dict(ids[other].bonds)
            assert np.isclose(back[f.id], area)
    assert sum(len(f.bonds) for f in r.fragments) > len(r.fragments)


def test_initial_velocity_falls_off_with_distance() -> None:
    v, t = _box(np.zeros(3), np.ones(3))
    near = mass_properties(v, t, 1.0)
    far = mass_properties(v + np.array([10.0, 0, 0]), t, 1.0)
    impact = np.array([-0.5, 0.5, 0.5])
    d = np.array([1.0, 0.0, 0.0])
    ln, _ = initial_velocity(near, impact, d, 5.0, 2.0, 0.5, 1.0)
    lf, _ = initial_velocity(far, impact, d, 5.0, 2.0, 0.5, 1.0)
    assert np.linalg.norm(ln) > 5 * np.linalg.norm(lf) > 0
    assert ln[0] > 0


def test_batched_physics_equals_one_fragment_at_a_time() -> None:
    """The one-pass physics of all fragments gives what the per-mesh functions give."""
    from cleave.engine.physics.bodies import initial_velocities, piece_physics

    pm = prepared("spot.obj")
    pat = cleave_patterns.build("uniform-64")
    r = fracture(pm, pat, FractureRequest(centre(pm), None, None, covering_scale(pm), 3))
    meshes = [f.mesh for f in r.fragments]
    batch = piece_physics(meshes, 1000.0)
    assert len(batch) == len(meshes) > 10
    for mesh, ph in zip(meshes, batch, strict=True):  # bit for bit
        one = mass_properties(mesh.positions, mesh.triangles, 1000.0)
        assert ph.mass.volume == one.volume and ph.mass.mass == one.mass
        assert ph.mass.center_of_mass.tobytes() == one.center_of_mass.tobytes()
        assert ph.mass.inertia.tobytes() == one.inertia.tobytes()
    for mesh, ph in zip(meshes, batch, strict=True):
        c = mesh.positions[mesh.triangles]
        area = 0.5 * np.linalg.norm(np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]), axis=1)
        ext, inner = area[~mesh.generated].sum(), area[mesh.generated].sum()
        assert np.isclose(ph.exterior_area, ext, rtol=1e-12)
        assert np.isclose(ph.interior_area, inner, rtol=1e-12)
    # the vectorised velocities match the per-fragment function
    impact, d = np.array(centre(pm)), np.array([0.0, 0.0, 1.0])
    com = np.array([ph.mass.center_of_mass for ph in batch])
    mass = np.array([ph.mass.mass for ph in batch])
    inertia = np.array([ph.mass.inertia for ph in batch])
    lin, ang = initial_velocities(com, mass, inertia, impact, d, 5.0, 0.5, 0.5, 1.0)
    for i, ph in enumerate(batch):
        lo, an = initial_velocity(ph.mass, impact, d, 5.0, 0.5, 0.5, 1.0)
        assert np.allclose(lin[i], lo, rtol=1e-12, atol=1e-15)
        assert np.allclose(ang[i], an, rtol=1e-9, atol=1e-12)
