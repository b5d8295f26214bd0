"""Cleave's geometry core: convex polytopes and bounded Voronoi cells (numpy, scipy, numba)."""

from cleave_geometry.errors import CleaveError, GeometryError
from cleave_geometry.polytope import (
    ConvexPolytope,
    cube,
    geodesic_sphere,
    polyhedron_volume,
    polytope_from_halfspaces,
)
from cleave_geometry.voronoi import ALGORITHM_VERSION, VoronoiCells, voronoi_cells

__all__ = [
    "ALGORITHM_VERSION",
    "CleaveError",
    "ConvexPolytope",
    "GeometryError",
    "VoronoiCells",
    "cube",
    "geodesic_sphere",
    "polyhedron_volume",
    "polytope_from_halfspaces",
    "voronoi_cells",
]
