"""The pattern model: a specification, and the cells and bond graph it generates."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cleave_geometry import ConvexPolytope, GeometryError, VoronoiCells, voronoi_cells
from cleave_patterns import sites as _sites
from cleave_patterns.errors import PatternError
from cleave_patterns.params import KINDS, check_cells, check_seed, normalize_params
from cleave_patterns.progress import ProgressCallback, no_progress
from cleave_patterns.region import Region

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PatternSpec:
    """What to generate: kind, cell count, seed, region and kind-specific parameters.

    Build with :meth:`create`, which validates and fills in defaults; equal specs
    generate byte-identical patterns.
    """

    kind: str
    cells: int
    seed: int
    region: Region
    params: dict[str, Any] = field(hash=False)

    @classmethod
    def create(
        cls,
        kind: str,
        cells: int | None = None,
        seed: int = 0,
        region: str | Region = "cube",
        **params: Any,
    ) -> PatternSpec:
        """Validate the inputs; ``cells`` may be omitted for ``points`` (= their count)."""
        if kind not in KINDS:
            raise PatternError(f"unknown pattern kind {kind!r}; expected one of {', '.join(KINDS)}")
        reg = region if isinstance(region, Region) else Region(region)  # type: ignore[arg-type]
        if kind == "points":
            pts = params.get("points")
            count = len(pts) if isinstance(pts, list | tuple) else None
            if cells is None:
                cells = count
            elif count is not None and cells != count:
                raise PatternError(f"cells ({cells}) differs from the number of points ({count})")
        if cells is None:
            raise PatternError("cells is required")
        n = check_cells(cells)
        return cls(kind, n, check_seed(seed), reg, normalize_params(kind, params, n))

    def to_json(self) -> dict[str, Any]:
        """The spec as stored in pattern metadata (and accepted by :meth:`from_json`)."""
        return {
            "kind": self.kind,
            "cells": self.cells,
            "seed": self.seed,
            "region": self.region.to_json(),
            "params": self.params,
        }

    @classmethod
    def from_json(cls, data: Any) -> PatternSpec:
        """Rebuild (and re-validate) a spec from :meth:`to_json` output."""
        if not isinstance(data, dict):
            raise PatternError("pattern spec must be a JSON object")
        region = Region.from_json(data.get("region"))
        params = data.get("params", {})
        if not isinstance(params, dict):
            raise PatternError("pattern params must be a JSON object")
        return cls.create(
            data.get("kind", ""), data.get("cells"), data.get("seed", 0), region, **params
        )


@dataclass(frozen=True)
class Cell:
    """One cell, self-contained: faces index ``vertices``, outward and counter-clockwise."""

    index: int
    site: FloatArray
    vertices: FloatArray
    faces: list[NDArray[np.int32]]
    neighbors: NDArray[np.int32]  # per face: neighbouring cell, or -1 for the region boundary
    normals: FloatArray  # per face: unit outward normal
    offsets: FloatArray  # per face: plane offset (normal · x = offset)
    areas: FloatArray
    volume: float
    centroid: FloatArray


@dataclass(frozen=True, eq=False)
class Pattern:
    """A generated (or loaded) pattern: its spec, cells and bond graph."""

    spec: PatternSpec
    cells: VoronoiCells
    generator_version: int

    def __post_init__(self) -> None:
        # The engine reads which region plane a boundary face lies on from its code; the
        # file keeps only -1 there. Derived here from the face's plane, for generated and
        # loaded patterns alike, the engine consumes exactly what the pattern ID hashes.
        coded = region_coded(self.cells, self.spec.region.polytope)
        object.__setattr__(self, "cells", coded)

    @property
    def count(self) -> int:
        """Number of cells."""
        return self.cells.count

    @property
    def volume_total(self) -> float:
        """Sum of the cell volumes (equals the region volume)."""
        return float(np.sum(self.cells.volumes))

    def cell(self, i: int) -> Cell:
        """Cell ``i`` as a self-contained object (``-1`` neighbours: region boundary)."""
        if not 0 <= i < self.count:
            raise IndexError(f"cell {i} out of range 0..{self.count - 1}")
        c = self.cells
        v0, v1 = c.cell_vertex_offsets[i], c.cell_vertex_offsets[i + 1]
        f0, f1 = c.cell_face_offsets[i], c.cell_face_offsets[i + 1]
        fo = c.face_vertex_offsets
        faces = [c.face_vertices[fo[f] : fo[f + 1]] for f in range(f0, f1)]
        return Cell(
            index=i,
            site=c.sites[i],
            vertices=c.vertices[v0:v1],
            faces=faces,
            neighbors=np.maximum(c.face_neighbors[f0:f1], -1),
            normals=c.face_normals[f0:f1],
            offsets=c.face_offsets[f0:f1],
            areas=c.face_areas[f0:f1],
            volume=float(c.volumes[i]),
            centroid=c.centroids[i],
        )

    @cached_property
    def bonds(self) -> tuple[NDArray[np.int32], FloatArray]:
        """The bond graph: pairs ``(i, j)`` with ``i < j`` sharing a face, and its area.

        A shared face appears in both cells; its area is taken as the mean of the two
        (they agree to rounding).
        """
        return bond_graph(self.cells)

    @cached_property
    def id(self) -> str:
        """Content ID: ``pat_`` + hex digest of the canonical file bytes."""
        from cleave_patterns.format import pattern_id, to_bytes

        return pattern_id(to_bytes(self))


def region_coded(cells: VoronoiCells, region: ConvexPolytope) -> VoronoiCells:
    """``cells`` whose region faces have the code ``-1 - k`` of the region plane ``k`` they
    lie on (the closest in normal and offset), derived from the faces' own planes alone."""
    nb = np.maximum(np.asarray(cells.face_neighbors), -1).astype(np.int32)
    outer = nb < 0
    if outer.any():
        reach = max(float(np.max(np.abs(region.offsets))), 1e-300)
        n, d = cells.face_normals[outer], cells.face_offsets[outer]
        fit = n @ region.normals.T - np.abs(d[:, None] - region.offsets[None, :]) / reach
        nb[outer] = -1 - np.argmax(fit, axis=1).astype(np.int32)
    if np.array_equal(nb, cells.face_neighbors):
        return cells
    nb.flags.writeable = bool(np.asarray(cells.face_neighbors).flags.writeable)
    return replace(cells, face_neighbors=nb)


def bond_graph(cells: VoronoiCells) -> tuple[NDArray[np.int32], FloatArray]:
    """Unique cell pairs sharing a face (``i < j``, sorted) and their shared-face areas."""
    owner = np.repeat(np.arange(cells.count), np.diff(cells.cell_face_offsets))
    nb = cells.face_neighbors
    interior = nb >= 0
    a = owner[interior]
    b = nb[interior].astype(np.int64)
    lo = np.minimum(a, b)
    hi = np.maximum(a, b)
    key = lo * cells.count + hi
    uniq, inverse, counts = np.unique(key, return_inverse=True, return_counts=True)
    area = np.bincount(inverse, weights=cells.face_areas[interior]) / counts
    pairs = np.column_stack([uniq // cells.count, uniq % cells.count]).astype(np.int32)
    return pairs, area


#: Version of the site generators and cell pipeline; part of every pattern's ID.
GENERATOR_VERSION = 1


def generate(spec: PatternSpec, progress: ProgressCallback = no_progress) -> Pattern:
    """Generate the pattern described by ``spec``; deterministic for equal specs."""
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(spec.seed)))
    region = spec.region
    p = spec.params
    kind = spec.kind
    try:
        if kind == "uniform" or kind == "lloyd":
            layout = _sites.uniform(spec.cells, rng, region)
        elif kind == "clustered":
            layout = _sites.clustered(spec.cells, rng, region, p)
        elif kind == "radial":
            layout = _sites.radial(spec.cells, rng, region, p)
        elif kind == "anisotropic":
            layout = _sites.anisotropic(spec.cells, rng, region, p)
        elif kind == "grid":
            layout = _sites.grid(spec.cells, rng, region, p)
        elif kind == "points":
            layout = _sites.points(region, p)
        else:  # pragma: no cover - PatternSpec.create rejects unknown kinds
            raise PatternError(f"unknown pattern kind {kind!r}")

        if kind == "lloyd":
            cells = _lloyd(layout.sites, region, int(p["iterations"]), progress)
        elif layout.metric is not None:
            inv = np.asarray(np.linalg.inv(layout.metric), dtype=np.float64)
            iso = voronoi_cells(
                layout.sites @ inv.T, region.polytope.transformed(inv), progress=progress
            )
            cells = iso.transformed(layout.metric)
        else:
            cells = voronoi_cells(layout.sites, region.polytope, progress=progress)
    except GeometryError as exc:
        raise PatternError(f"cannot build {kind} cells: {exc}") from exc
    return Pattern(spec=spec, cells=cells, generator_version=GENERATOR_VERSION)


def _lloyd(
    start: FloatArray, region: Region, iterations: int, progress: ProgressCallback
) -> VoronoiCells:
    pts = start
    steps = iterations + 1
    for it in range(steps):

        def report(fraction: float, done: int = it) -> None:
            progress((done + fraction) / steps)

        cells = voronoi_cells(pts, region.polytope, progress=report)
        pts = cells.centroids
    return cells
