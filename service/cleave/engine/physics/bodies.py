"""Physics data of fragments: mass properties, covering hulls, initial velocities."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import ConvexHull, QhullError

from cleave.engine._parallel import run_parts, split_weighted
from cleave.engine.physics._kdop_kernel import (
    hull_arrays,
    hull_normals,
    kdop,
    kdop_corners,
    mass_many,
    piece_sums,
    polyhedral_integrals,
    support_box,
)
from cleave.prep.model import ConvexPiece, SurfaceMesh

FloatArray = NDArray[np.float64]

_NO_DIRS = np.zeros((0, 3))
_MULT = np.array([1 / 6, 1 / 24, 1 / 24, 1 / 24, 1 / 60, 1 / 60, 1 / 60, 1 / 120, 1 / 120, 1 / 120])


@dataclass(frozen=True)
class MassProperties:
    """Volume, mass, centre of mass and inertia tensor about the centre of mass."""

    volume: float
    mass: float
    center_of_mass: FloatArray
    inertia: FloatArray


def mass_properties(
    positions: FloatArray, triangles: NDArray[np.integer], density: float
) -> MassProperties:
    """Mass properties of a closed, outward-wound triangle mesh (Eberly's polyhedral
    integrals, evaluated about the bounding-box centre for accuracy)."""
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    _, lo, hi = support_box(pos, _NO_DIRS)
    ref = 0.5 * (lo + hi)
    raw = polyhedral_integrals(pos, np.ascontiguousarray(triangles, dtype=np.int64), ref)
    return from_integrals(raw, ref, density)


def from_integrals(raw: FloatArray, ref: FloatArray, density: float) -> MassProperties:
    """Mass properties from the (unscaled) polyhedral integrals about ``ref``."""
    integ = raw * _MULT
    vol = float(integ[0])
    if not vol > 0:
        return MassProperties(vol, vol * density, ref.copy(), np.zeros((3, 3)))
    cm = integ[1:4] / vol
    ixx = integ[5] + integ[6] - vol * (cm[1] ** 2 + cm[2] ** 2)
    iyy = integ[4] + integ[6] - vol * (cm[2] ** 2 + cm[0] ** 2)
    izz = integ[4] + integ[5] - vol * (cm[0] ** 2 + cm[1] ** 2)
    ixy = -(integ[7] - vol * cm[0] * cm[1])
    iyz = -(integ[8] - vol * cm[1] * cm[2])
    ixz = -(integ[9] - vol * cm[2] * cm[0])
    inertia = density * np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    return MassProperties(vol, vol * density, cm + ref, inertia)


@dataclass(frozen=True)
class PiecePhysics:
    """Mass properties and surface areas of one fragment's mesh."""

    mass: MassProperties
    exterior_area: float
    interior_area: float


def piece_physics(meshes: Sequence[SurfaceMesh], density: float) -> list[PiecePhysics]:
    """:func:`mass_properties` and the exterior and cut (``generated``) areas of many
    closed meshes, bit-identical to :func:`mass_properties` but computed in two compiled
    passes: the sums of all meshes in one, their mass properties in one. (The collision
    shapes are :mod:`cleave.engine.collision.shapes`'s.)"""
    if not meshes:
        return []
    k = len(meshes)
    voff = np.zeros(k + 1, dtype=np.int64)
    toff = np.zeros(k + 1, dtype=np.int64)
    np.cumsum([len(m.positions) for m in meshes], out=voff[1:])
    np.cumsum([len(m.triangles) for m in meshes], out=toff[1:])
    pos = np.ascontiguousarray(np.concatenate([m.positions for m in meshes]), dtype=np.float64)
    tri = np.concatenate([m.triangles for m in meshes])
    if tri.dtype != np.int32:  # the kernel reads int32 (the meshes' own) or int64 rows
        tri = tri.astype(np.int64)
    tri = np.ascontiguousarray(tri)
    cut = np.ascontiguousarray(np.concatenate([m.generated for m in meshes]), dtype=np.bool_)
    raw, ref, areas, _, _ = _piece_sums(pos, tri, cut, voff, toff, _NO_DIRS)
    # ``x ** 2`` of a NumPy scalar is libm's pow (not always ``x * x``): the kernel calls
    # pow with this run-time exponent, so it matches :func:`from_integrals` bit for bit
    vol, com, inertia = mass_many(raw, ref, _MULT, float(density), 2.0)
    vols = vol.tolist()
    ext = areas[:, 0].tolist()
    inner = areas[:, 1].tolist()
    out = []
    for i in range(k):
        v = vols[i]
        mp = MassProperties(v, v * density, com[i], inertia[i])
        out.append(PiecePhysics(mp, ext[i], inner[i]))
    return out


def _piece_sums(
    pos: FloatArray,
    tri: NDArray[np.integer],
    cut: NDArray[np.bool_],
    voff: NDArray[np.int64],
    toff: NDArray[np.int64],
    dirs: FloatArray,
) -> tuple[FloatArray, ...]:
    """:func:`piece_sums`, the pieces split over the engine's threads (each piece's sums
    are its own, so the split changes no bit)."""

    def run(f0: int, f1: int) -> tuple[FloatArray, ...]:
        out: tuple[FloatArray, ...] = piece_sums(
            pos, tri, cut, voff[f0 : f1 + 1], toff[f0 : f1 + 1], dirs
        )
        return out

    done = run_parts(run, split_weighted(np.diff(toff)))
    if len(done) == 1:
        return done[0]
    return tuple(np.concatenate(x) for x in zip(*done, strict=True))


def _directions(count: int) -> FloatArray:
    """``count`` near-uniform unit directions (Fibonacci sphere, deterministic)."""
    i = np.arange(count) + 0.5
    phi = np.arccos(1.0 - 2.0 * i / count)
    theta = math.pi * (1.0 + 5.0**0.5) * i
    return np.column_stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)])


def _hull_piece(points: FloatArray) -> ConvexPiece | None:
    try:
        hull = ConvexHull(points)
    except (QhullError, ValueError):
        return None
    pts = np.ascontiguousarray(points, dtype=np.float64)
    simplices = np.ascontiguousarray(hull.simplices)
    # outward: the sign of NumPy's einsum of the normals, whose summation order the
    # kernels would not reproduce (the sign of a degenerate triangle's could differ)
    flip = np.einsum("ij,ij->i", hull_normals(pts, simplices), hull.equations[:, :3]) < 0
    verts, tris = hull_arrays(pts, simplices, flip)
    return ConvexPiece(vertices=verts, triangles=tris)


def hull_directions(budget: int) -> FloatArray:
    """The k-DOP directions :func:`collision_hull` uses for a vertex ``budget``."""
    return _kdop_directions(max(4, min(26, (budget + 4) // 2)))


def collision_hull(
    points: FloatArray, budget: int, support: tuple[FloatArray, float] | None = None
) -> ConvexPiece | None:
    """A convex hull covering ``points`` with at most ``budget`` vertices: the exact hull
    when there are few points, else the k-DOP of the points (their support planes along
    ``(budget + 4) // 2`` fixed directions, at most ``budget`` vertices). ``support``:
    the points' support along :func:`hull_directions` and their bounding box's largest
    side, when already known."""
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) <= budget:
        return _hull_piece(pts)
    dirs = hull_directions(budget)
    if support is None:
        sup, lo, hi = support_box(np.ascontiguousarray(pts), dirs)
        size = float(np.max(hi - lo))
    else:
        sup, size = support
    verts, tris = kdop(dirs, sup, 1e-9 * max(size, 1e-300), *_kdop_corners(len(dirs)))
    if 4 <= len(verts) <= budget and len(tris) >= 4:
        return ConvexPiece(vertices=verts, triangles=tris)
    return _hull_piece(pts)


@cache
def _kdop_corners(count: int) -> tuple[NDArray[np.int64], FloatArray, NDArray[np.int64]]:
    """:func:`kdop_corners` of the ``count`` directions and, for every corner candidate,
    the direction to test it against first (computed once per count): the one deepest
    inside the cone of its three directions (the largest smallest coefficient of the
    direction in their basis), as that plane cuts off most candidates that are no
    corners. Only the order of the tests depends on it, never the k-DOP."""
    dirs = _kdop_directions(count)
    triples, inverse = kdop_corners(dirs)
    coef = np.einsum("tcr,qc->tqr", inverse, dirs).min(axis=2)
    coef[np.arange(len(triples))[:, None], triples] = -np.inf
    first = np.ascontiguousarray(np.argmax(coef, axis=1), dtype=np.int64)
    return triples, inverse, first


def kdop_directions(count: int) -> FloatArray:
    """``count`` fixed unit directions (see :func:`_kdop_directions`; computed once)."""
    return _kdop_directions(count)


@cache
def _kdop_directions(count: int) -> FloatArray:
    """``count`` fixed unit directions: the 13 axes of the 26-DOP (both signs), or fewer
    from a Fibonacci sphere."""
    if count >= 26:
        axes = []
        for v in (
            (1, 0, 0),
            (0, 1, 0),
            (0, 0, 1),
            (1, 1, 0),
            (1, -1, 0),
            (1, 0, 1),
            (1, 0, -1),
            (0, 1, 1),
            (0, 1, -1),
            (1, 1, 1),
            (1, 1, -1),
            (1, -1, 1),
            (-1, 1, 1),
        ):
            a = np.asarray(v, dtype=np.float64)
            axes.append(a / np.linalg.norm(a))
        d = np.asarray(axes)
        return np.vstack([d, -d])
    return _directions(count)


def initial_velocity(
    mass: MassProperties,
    impact: FloatArray,
    direction: FloatArray,
    speed: float,
    falloff: float,
    spread: float,
    spin: float,
) -> tuple[FloatArray, FloatArray]:
    """Suggested linear and angular velocity of a fragment pushed from the impact point.

    Speed ``speed · w`` with ``w = 1 / (1 + (d / falloff)^2)`` (``d``: distance of the
    centre of mass from the impact), along the impact direction blended (``spread``) with
    the radial direction; the angular velocity is ``spin · I⁻¹ (r × m v)`` with ``r`` the
    lever arm from the centre of mass to the impact point.
    """
    lin, ang = initial_velocities(
        mass.center_of_mass[None, :],
        np.array([mass.mass]),
        np.asarray(mass.inertia)[None, :, :],
        impact,
        direction,
        speed,
        falloff,
        spread,
        spin,
    )
    return lin[0], ang[0]


def initial_velocities(
    com: FloatArray,
    mass: FloatArray,
    inertia: FloatArray,
    impact: FloatArray,
    direction: FloatArray,
    speed: float,
    falloff: float,
    spread: float,
    spin: float,
) -> tuple[FloatArray, FloatArray]:
    """:func:`initial_velocity` of many fragments at once: centres of mass ``(k, 3)``,
    masses ``(k,)``, inertia tensors ``(k, 3, 3)``; returns ``(k, 3)`` twice."""
    d = np.asarray(direction, dtype=np.float64)
    r = com - np.asarray(impact, dtype=np.float64)
    dist = np.sqrt(np.einsum("ij,ij->i", r, r))
    far = dist > 0
    radial = np.where(far[:, None], r / np.where(far, dist, 1.0)[:, None], d)
    push = (1.0 - spread) * d + spread * radial
    norm = np.sqrt(np.einsum("ij,ij->i", push, push))
    push = np.where((norm > 0)[:, None], push / np.where(norm > 0, norm, 1.0)[:, None], d)
    w = 1.0 / (1.0 + (dist / falloff) ** 2)
    lin = (speed * w)[:, None] * push
    ang = np.zeros_like(lin)
    spinning = np.flatnonzero(mass > 0) if spin > 0 else np.zeros(0, dtype=np.int64)
    if len(spinning):
        moment = np.cross(-r[spinning], mass[spinning, None] * lin[spinning])
        try:
            ang[spinning] = spin * np.linalg.solve(inertia[spinning], moment[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:  # a singular tensor: solve one by one
            for i, m in zip(spinning.tolist(), moment, strict=True):
                try:
                    ang[i] = spin * np.linalg.solve(inertia[i], m)
                except np.linalg.LinAlgError:
                    ang[i] = 0.0
    return lin, ang
