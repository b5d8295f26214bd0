"""Fracture orchestration: align, cut, merge tiny islands, attributes, physics, stream."""

from __future__ import annotations

import hashlib
import time
from collections.abc import Iterator
from typing import Any

import numpy as np

from cleave.engine._gc import paused
from cleave.engine._parallel import run_parts
from cleave.engine.attributes.assemble import Assembled, assemble
from cleave.engine.collision.shapes import FragmentPart, compound_shapes
from cleave.engine.cut import fast, reference
from cleave.engine.cut.fast import FastCutError
from cleave.engine.islands.merge import RawIsland, merge_tiny, order
from cleave.engine.model import FractureResult, Fragment
from cleave.engine.physics.bodies import PiecePhysics, initial_velocities, piece_physics
from cleave.engine.physics.bonds import bond_graph
from cleave.engine.placement.align import Alignment, Cover, align
from cleave.engine.placement.cells import AlignedCells, align_cells
from cleave.engine.request import ENGINE_VERSION, FractureRequest, result_id
from cleave.engine.source.surface import Source, source_from_prepared, source_from_surface
from cleave.errors import FractureError
from cleave.prep.model import PreparedMesh
from cleave_patterns import Pattern

Target = PreparedMesh | Fragment | Source


def as_source(target: Target, uv_scale: float = 1.0) -> Source:
    """The source of a prepared mesh, of an earlier fragment (repeated fracture), or itself."""
    if isinstance(target, Source):
        return target
    if isinstance(target, PreparedMesh):
        return source_from_prepared(target, uv_scale)
    if isinstance(target, Fragment):
        return source_from_surface(target.id, target.mesh, target.hulls, uv_scale)
    raise FractureError(f"cannot fracture a {type(target).__name__}")


def _fragment_id(result_id: str, cell: int, island: int) -> str:
    """``content_id("frg_", [result_id, cell, island], 24)``, the JSON written directly (the
    result ID is ``res_`` and hex digits: nothing to escape)."""
    raw = f'["{result_id}",{int(cell)},{int(island)}]'.encode()
    return "frg_" + hashlib.sha256(raw).hexdigest()[:24]


def _part(isl: RawIsland, assembled: Assembled) -> FragmentPart:
    """What the collision shapes need of an island: its cells, mesh and each triangle's
    source triangle (-1: a cut face)."""
    piece = isl.piece
    src = np.where(piece.from_mesh, piece.face_id, -1).astype(np.int64)
    cells = isl.cells_of_triangles()
    return FragmentPart(isl.cell, tuple(isl.merged), assembled.mesh, src, piece.volume, cells)


class FractureStream:
    """A fracture in progress: the cut is done on construction (``count`` is known); the
    fragments' physics data is computed as :meth:`fragments` yields them."""

    def __init__(self, target: Target, pattern: Pattern, request: FractureRequest) -> None:
        with paused():
            self._start(target, pattern, request)

    def _start(self, target: Target, pattern: Pattern, request: FractureRequest) -> None:
        t0 = time.perf_counter()
        self.options = opts = request.options
        self.source = src = as_source(target, opts.interior_uv_scale).with_interior(
            opts.interior_style()
        )
        radius = request.radius
        region = pattern.spec.region.polytope
        cover = Cover(src.hull_points(), region.normals, region.offsets)
        self.alignment: Alignment = align(
            src.surface, request.impact, request.direction, request.scale, request.seed, cover
        )
        self.pattern_id = pattern.id
        self.request: dict[str, Any] = {
            "source": src.id,
            "pattern": pattern.id,
            **request.to_json(),
            "engine": ENGINE_VERSION,
        }
        self.id = result_id(src.id, pattern.id, request)
        self.cells: AlignedCells = align_cells(pattern, self.alignment)
        if radius is None:
            self.broken = np.ones(self.cells.count, dtype=bool)
        else:
            d = np.linalg.norm(self.cells.sites - self.alignment.origin, axis=1)
            self.broken = d <= radius
        self.local = radius is not None
        self.timings: dict[str, float] = {"align": time.perf_counter() - t0}
        self.fallback: dict[str, str] | None = None  # why the fast kernel was not used
        t1 = time.perf_counter()
        raw = self._cut()
        self.timings["cut"] = time.perf_counter() - t1
        t2 = time.perf_counter()
        tol = 1e-9 * max(src.size, 1e-300)
        raw = merge_tiny(order(raw), opts.min_volume * src.volume, 1e3 * tol)
        self._raw: list[RawIsland] = raw
        self._parts: list[Assembled] = [
            assemble(src, self.cells, isl.piece, opts.interior_uv_scale, isl.attrs) for isl in raw
        ]
        island_no: dict[int, int] = {}
        self._ids: list[str] = []
        self._islands: list[int] = []
        for isl in raw:
            k = island_no.get(isl.cell, 0)
            island_no[isl.cell] = k + 1
            self._islands.append(k)
            self._ids.append(_fragment_id(self.id, isl.cell, k))
        self.timings["assemble"] = time.perf_counter() - t2
        t3 = time.perf_counter()

        # the physics here, the bond graph on another of the engine's threads meanwhile
        def step(which: int) -> Any:
            if which == 0:
                return piece_physics([a.mesh for a in self._parts], opts.density)
            return bond_graph(self._parts, self.cells, self.broken, 1e3 * tol)

        physics, bonds = run_parts(step, [(0,), (1,)])
        self._physics: list[PiecePhysics] = physics
        self._bonds: list[dict[int, float]] = bonds
        falloff = opts.falloff if opts.falloff is not None else self.alignment.scale
        self._velocities = initial_velocities(
            np.array([ph.mass.center_of_mass for ph in self._physics]).reshape(-1, 3),
            np.array([ph.mass.mass for ph in self._physics]),
            np.array([ph.mass.inertia for ph in self._physics]).reshape(-1, 3, 3),
            self.alignment.origin,
            self.alignment.direction,
            opts.speed,
            falloff,
            opts.spread,
            opts.spin,
        )
        self.timings["physics"] = time.perf_counter() - t3  # and the bonds
        t4 = time.perf_counter()
        self._shapes = compound_shapes(
            src,
            self.cells,
            self.broken,
            [_part(isl, a) for isl, a in zip(raw, self._parts, strict=True)],
            opts.hull_vertices,
            opts.max_hulls,
        )
        self.timings["shapes"] = time.perf_counter() - t4
        self.fragments_done: list[Fragment] = []

    def _cut(self) -> list[RawIsland]:
        if self.options.kernel == "auto":
            try:
                return fast.cut(
                    self.source, self.cells, self.broken, self.options.interior_uv_scale
                )
            except FastCutError as exc:
                self.fallback = {"check": exc.check, "detail": exc.detail}
        return reference.cut(self.source, self.cells, self.broken, self.local)

    @property
    def broken_cells(self) -> list[int]:
        """The broken cells that reach the mesh (each yields at least one fragment)."""
        return sorted({isl.cell for isl in self._raw if not isl.remainder})

    @property
    def count(self) -> int:
        """Number of fragments this fracture yields."""
        return len(self._raw)

    def header(self) -> dict[str, Any]:
        """What is known before the first fragment: identity, counts, alignment."""
        return {
            "id": self.id,
            "source": self.source.id,
            "pattern": self.pattern_id,
            "fragments": self.count,
            "alignment": self.alignment.to_json(),
            "request": self.request,
        }

    def fragments(self) -> Iterator[Fragment]:
        """Yield every fragment with its physics data."""
        for i in range(len(self._raw)):
            frag = self._fragment(i)
            self.fragments_done.append(frag)
            yield frag

    def _fragment(self, i: int) -> Fragment:
        """Fragment ``i`` with its physics data."""
        isl = self._raw[i]
        ph = self._physics[i]
        mp = ph.mass
        bonds = tuple((self._ids[j], float(a)) for j, a in sorted(self._bonds[i].items()))
        return Fragment(
            id=self._ids[i],
            parent_id=self.source.id,
            cell=isl.cell,
            island=self._islands[i],
            remainder=isl.remainder,
            mesh=self._parts[i].mesh,
            volume=mp.volume,
            mass=mp.mass,
            center_of_mass=mp.center_of_mass,
            inertia=mp.inertia,
            hulls=self._shapes[i],
            bonds=bonds,
            linear_velocity=self._velocities[0][i],
            angular_velocity=self._velocities[1][i],
            exterior_area=ph.exterior_area,
            interior_area=ph.interior_area,
            interior_material=self.source.interior_material,
            merged_cells=tuple(sorted(set(isl.merged))),
        )

    def result(self) -> FractureResult:
        """Consume the remaining fragments and return the whole result."""
        if len(self.fragments_done) < self.count:
            for _ in self.fragments():
                pass
        return FractureResult(
            id=self.id,
            source_id=self.source.id,
            pattern_id=self.pattern_id,
            alignment=self.alignment,
            fragments=list(self.fragments_done),
            request=self.request,
            timings=dict(self.timings),
            fallback=self.fallback,
        )


def fracture_stream(target: Target, pattern: Pattern, request: FractureRequest) -> FractureStream:
    """Start a fracture; iterate ``.fragments()`` to receive them one by one."""
    return FractureStream(target, pattern, request)


def fracture(target: Target, pattern: Pattern, request: FractureRequest) -> FractureResult:
    """Fracture ``target`` (a prepared mesh, or a fragment for repeated fracture) with
    ``pattern`` aligned as ``request`` says; every fragment closed, with physics data."""
    return FractureStream(target, pattern, request).result()
