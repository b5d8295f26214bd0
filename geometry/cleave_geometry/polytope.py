"""Convex polytopes given by half-spaces, with an explicit boundary mesh."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import ConvexHull, HalfspaceIntersection, cKDTree

from cleave_geometry.errors import GeometryError

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class ConvexPolytope:
    """A bounded convex polytope ``{x : normals @ x <= offsets}``.

    ``faces`` are counter-clockwise (seen from outside) cycles of indices into
    ``vertices``; face ``k`` lies on plane ``k`` (every plane carries a face).
    """

    normals: FloatArray
    offsets: FloatArray
    vertices: FloatArray
    faces: tuple[IntArray, ...]

    @property
    def volume(self) -> float:
        """Enclosed volume."""
        return float(polyhedron_volume(self.vertices, self.faces))

    def contains(self, points: FloatArray, tol: float = 0.0) -> NDArray[np.bool_]:
        """Boolean mask of ``points`` (n, 3) lying inside (within ``tol``)."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        return np.asarray(np.all(pts @ self.normals.T <= self.offsets + tol, axis=1))

    def transformed(self, matrix: FloatArray) -> ConvexPolytope:
        """Image under the invertible linear map ``x -> matrix @ x``."""
        m = np.asarray(matrix, dtype=np.float64)
        inv_t = np.linalg.inv(m).T
        normals = self.normals @ inv_t.T  # (M^-T n)
        scale = np.linalg.norm(normals, axis=1)
        flip = np.linalg.det(m) < 0
        faces = tuple(f[::-1].copy() for f in self.faces) if flip else self.faces
        return ConvexPolytope(
            normals=normals / scale[:, None],
            offsets=self.offsets / scale,
            vertices=self.vertices @ m.T,
            faces=faces,
        )

    def bounding_radius(self) -> float:
        """Largest distance of a vertex from the origin."""
        return float(np.max(np.linalg.norm(self.vertices, axis=1)))


def polyhedron_volume(vertices: FloatArray, faces: tuple[IntArray, ...] | list[IntArray]) -> float:
    """Volume of a closed polyhedron with outward-wound polygon faces."""
    total = 0.0
    for face in faces:
        a = vertices[face[0]]
        b = vertices[face[1:-1]]
        c = vertices[face[2:]]
        total += float(np.sum(np.einsum("j,ij->i", a, np.cross(b, c))))
    return total / 6.0


def polytope_from_halfspaces(normals: FloatArray, offsets: FloatArray) -> ConvexPolytope:
    """Build the polytope ``{x : normals @ x <= offsets}`` containing the origin strictly.

    Raises :class:`GeometryError` if the set is unbounded, empty, or has redundant planes.
    """
    n = np.asarray(normals, dtype=np.float64)
    d = np.asarray(offsets, dtype=np.float64)
    if n.ndim != 2 or n.shape[1] != 3 or d.shape != (n.shape[0],):
        raise GeometryError("half-spaces need normals of shape (k, 3) and offsets of shape (k,)")
    lengths = np.linalg.norm(n, axis=1)
    if not np.all(np.isfinite(n)) or not np.all(np.isfinite(d)) or np.any(lengths == 0):
        raise GeometryError("half-spaces must be finite with non-zero normals")
    n = n / lengths[:, None]
    d = d / lengths
    if np.any(d <= 0):
        raise GeometryError("the region must contain the origin strictly inside")
    try:
        hs = HalfspaceIntersection(np.hstack([n, -d[:, None]]), np.zeros(3))
    except Exception as exc:  # scipy raises QhullError / ValueError
        raise GeometryError(f"half-spaces do not bound a region: {exc}") from exc
    pts = hs.intersections
    if not np.all(np.isfinite(pts)) or np.max(np.abs(pts)) > 1e12:
        raise GeometryError("half-spaces do not bound a region")
    pts = _merge_close(pts, 1e-9 * max(1.0, float(np.max(np.abs(pts)))))
    hull = ConvexHull(pts)
    verts = hull.points[np.unique(hull.simplices)]
    # Group vertices by the planes they lie on.
    tol = 1e-9 * max(1.0, float(np.max(np.abs(verts))))
    dist = verts @ n.T - d  # (V, k), <= 0 inside
    faces: list[IntArray] = []
    for k in range(n.shape[0]):
        on = np.flatnonzero(np.abs(dist[:, k]) <= tol)
        if on.size < 3:
            raise GeometryError(f"region plane {k} is redundant (does not carry a face)")
        faces.append(_order_face(verts, on, n[k]))
    return ConvexPolytope(normals=n, offsets=d, vertices=verts, faces=tuple(faces))


def _merge_close(points: FloatArray, tol: float) -> FloatArray:
    """Drop points within ``tol`` of an earlier point (several planes through one vertex)."""
    pairs = cKDTree(points).query_pairs(tol, output_type="ndarray")
    keep = np.ones(len(points), dtype=bool)
    keep[np.maximum(pairs[:, 0], pairs[:, 1])] = False
    return np.asarray(points[keep])


def _order_face(verts: FloatArray, idx: IntArray, normal: FloatArray) -> IntArray:
    """Order the co-planar vertices ``idx`` counter-clockwise around ``normal``."""
    pts = verts[idx]
    centre = pts.mean(axis=0)
    u = pts[0] - centre
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    rel = pts - centre
    angles = np.arctan2(rel @ v, rel @ u)
    return np.asarray(idx[np.argsort(angles, kind="stable")], dtype=np.int64)


def cube(half: float = 1.0) -> ConvexPolytope:
    """The axis-aligned cube ``[-half, half]^3``."""
    normals = np.array(
        [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.float64
    )
    return polytope_from_halfspaces(normals, np.full(6, float(half)))


def geodesic_sphere(radius: float = 1.0, subdivisions: int = 2) -> ConvexPolytope:
    """A convex polyhedron inscribed in the sphere: a subdivided icosahedron's hull.

    ``subdivisions=2`` gives 162 vertices and 320 triangular faces.
    """
    t = (1.0 + 5.0**0.5) / 2.0
    v = np.array(
        [
            [-1, t, 0],
            [1, t, 0],
            [-1, -t, 0],
            [1, -t, 0],
            [0, -1, t],
            [0, 1, t],
            [0, -1, -t],
            [0, 1, -t],
            [t, 0, -1],
            [t, 0, 1],
            [-t, 0, -1],
            [-t, 0, 1],
        ],
        dtype=np.float64,
    )
    verts = v / np.linalg.norm(v, axis=1)[:, None]
    for _ in range(subdivisions):
        verts = _subdivide_on_sphere(verts)
    hull = ConvexHull(verts * radius)
    normals = hull.equations[:, :3]
    offsets = -hull.equations[:, 3]
    return polytope_from_halfspaces(normals, offsets)


def _subdivide_on_sphere(verts: FloatArray) -> FloatArray:
    """Add the (re-normalised) midpoint of every hull edge to points on the unit sphere."""
    tris = ConvexHull(verts).simplices
    edges = np.sort(np.vstack([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]]), axis=1)
    edges = np.unique(edges, axis=0)
    mids = verts[edges[:, 0]] + verts[edges[:, 1]]
    mids /= np.linalg.norm(mids, axis=1)[:, None]
    return np.vstack([verts, mids])
