"""The prepared-mesh data model shared by mesh preparation (producer) and the fracture
engine (consumer). Arrays are read-only numpy arrays.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cleave.prep.accel import TriangleGrid
from cleave.prep.materials import MaterialSet

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class SurfaceMesh:
    """A closed, consistently outward-wound 2-manifold triangle mesh with render attributes.

    * ``positions`` (V, 3) float64 — welded by position (UV/normal seams merged), so the
      topology is closed;
    * ``triangles`` (T, 3) int32 — indices into ``positions``;
    * ``corner_uvs`` (T, 3, 2) float32 or ``None`` — UV per triangle corner (seams kept);
    * ``corner_normals`` (T, 3, 3) float32 — unit normal per triangle corner;
    * ``materials`` (T,) int32 — material (submesh) index per triangle, into
      ``material_names``;
    * ``generated`` (T,) bool — True for triangles that repair added to close the mesh
      (hole fills, caps): not part of the visible surface, the engine treats them as
      interior;
    * ``material_set`` — the materials' descriptions (glTF PBR factors and textures),
      aligned with ``material_names``, or ``None`` when nothing is known of them.
    """

    positions: FloatArray
    triangles: NDArray[np.int32]
    corner_uvs: NDArray[np.float32] | None
    corner_normals: NDArray[np.float32]
    materials: NDArray[np.int32]
    generated: NDArray[np.bool_]
    material_names: tuple[str, ...] = ("default",)
    material_set: MaterialSet | None = None

    @property
    def triangle_count(self) -> int:
        """Number of triangles."""
        return int(self.triangles.shape[0])


@dataclass(frozen=True, eq=False)
class ConvexPiece:
    """One convex piece of the decomposition: hull vertices and outward triangles."""

    vertices: FloatArray
    triangles: NDArray[np.int32]


@dataclass(frozen=True, eq=False)
class PreparedMesh:
    """A mesh prepared once, offline, for fracture requests.

    ``id`` is a content hash of the source bytes, the preparation parameters and the
    artifact format version. ``diagnosis`` is the JSON report of ``cleave mesh info``;
    ``repairs`` lists what preparation changed, in words; ``decomposition`` reports
    ``pieces``, ``coverage``, ``excess`` and ``seconds`` for ``hulls`` (``seconds`` is
    not stored in the artifact, so it is absent after loading one). ``grid`` is a
    uniform grid of the surface triangles' bounding boxes (see :mod:`cleave.prep.accel`)
    so that a cell can look up only the triangles near it.
    """

    id: str
    surface: SurfaceMesh
    volume: float
    bounds: FloatArray  # (2, 3): min, max
    hulls: tuple[ConvexPiece, ...]
    diagnosis: dict[str, Any] = field(default_factory=dict)
    repairs: tuple[str, ...] = ()
    decomposition: dict[str, Any] = field(default_factory=dict)
    params: dict[str, Any] = field(default_factory=dict)
    source: dict[str, Any] = field(default_factory=dict)
    grid: TriangleGrid | None = None
