"""Standard glTF physics for fragment nodes.

Every fragment node becomes a dynamic rigid body that an engine builds without glue code:

* ``OMI_physics_body`` (canonical): the fragment node carries ``motion`` (``dynamic``; mass,
  centre of mass, principal inertia and its orientation, linear and angular velocity);
  each collision shape is a child node carrying ``collider.shape``, an index into the
  document-level ``OMI_physics_shape`` list, whose ``convex`` entries name a glTF mesh
  (``POSITION`` + ``indices``, one primitive) holding the shape's hull. Godot 4 imports
  this as a ``RigidBody3D`` with one ``CollisionShape3D`` per shape.
* ``KHR_physics_rigid_bodies`` (the Khronos draft, release candidate): the same numbers
  as ``motion`` on the fragment node, and ``collider.geometry`` (``convexHull: true``) on
  the same child nodes, naming a node outside the scene whose ``mesh`` is the shape's
  mesh (as the draft's samples do; no ``KHR_implicit_shapes`` shape is used).

Frame: the fragment node is translated to the centre of mass (no rotation, no scale), so
``centerOfMass`` is zero and the shapes' vertices, like the render mesh's, are relative
to it; child nodes have the identity transform. Axes and units are the mesh's own (glTF
reads them as +Y up, right-handed, metres); mass is ``density`` × volume in those units.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from cleave.prep.model import ConvexPiece

FloatArray = NDArray[np.float64]

OMI_BODY = "OMI_physics_body"
OMI_SHAPE = "OMI_physics_shape"
KHR_BODIES = "KHR_physics_rigid_bodies"

#: glTF constants used by the shape meshes.
FLOAT, UNSIGNED_INT = 5126, 5125
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
TRIANGLES = 4

#: Eigenvalues below this fraction of the largest are raised to it (a sliver's numerical
#: zero), since KHR_physics_rigid_bodies reads a zero moment as infinite.
_MIN_MOMENT = 1e-12
#: Off-diagonal entries below this fraction of the largest entry count as zero, so an
#: axis-aligned tensor keeps its axes (identity orientation, moments in x, y, z order).
_DIAGONAL = 1e-12


@dataclass(frozen=True, eq=False)
class BodyPhysics:
    """A rigid body's physics in mesh coordinates: mass, inertia tensor about the centre
    of mass, initial velocities, and convex collision shapes (outward triangles)."""

    mass: float
    inertia: FloatArray
    linear_velocity: FloatArray
    angular_velocity: FloatArray
    shapes: tuple[ConvexPiece, ...] = field(default=())


class Builder(Protocol):
    """The GLB writer's binary chunk: blocks of bytes with views and accessors."""

    def block(self, data: NDArray[np.uint8]) -> int: ...

    def accessor(
        self,
        offset: int,
        count: int,
        kind: str,
        ctype: int,
        target: int,
        bounds: FloatArray | None = None,
    ) -> int: ...


def _quaternion(r: FloatArray) -> list[float]:
    """The unit quaternion ``[x, y, z, w]`` of rotation matrix ``r`` (``w ≥ 0``)."""
    t = float(np.trace(r))
    if t > 0:
        s = 2.0 * np.sqrt(t + 1.0)
        q = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1], 0.25 * s * s])
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(max(1.0 + r[i, i] - r[j, j] - r[k, k], 0.0))
        q = np.zeros(4)
        q[i] = 0.25 * s * s
        q[j] = r[j, i] + r[i, j]
        q[k] = r[k, i] + r[i, k]
        q[3] = r[k, j] - r[j, k]
    q /= np.linalg.norm(q)
    if q[3] < 0:
        q = -q
    out: list[float] = q.tolist()
    return out


def principal_inertia(inertia: FloatArray) -> tuple[list[float], list[float]] | None:
    """The principal moments and the quaternion ``[x, y, z, w]`` rotating the principal
    axes into the node's axes (``I = R diag(d) Rᵀ``), or ``None`` when the tensor is zero
    or not finite. Conventions (deterministic): an axis-aligned tensor keeps its axes
    (identity); otherwise the moments ascend, the first two axes have their
    largest-magnitude component positive, the third is their cross product, and the
    quaternion has ``w ≥ 0``."""
    t = np.asarray(inertia, dtype=np.float64).reshape(3, 3)
    t = 0.5 * (t + t.T)
    scale = float(np.abs(t).max())
    if not (np.isfinite(t).all() and scale > 0):
        return None
    off = t - np.diag(np.diag(t))
    if float(np.abs(off).max()) <= _DIAGONAL * scale:
        moments, axes = np.diag(t).copy(), np.eye(3)
    else:
        moments, axes = np.linalg.eigh(t)
        for c in range(2):
            col = axes[:, c]
            if col[int(np.argmax(np.abs(col)))] < 0:
                axes[:, c] = -col
        axes[:, 2] = np.cross(axes[:, 0], axes[:, 1])
    top = float(moments.max())
    if not top > 0:
        return None
    diag: list[float] = np.maximum(moments, _MIN_MOMENT * top).tolist()
    return diag, _quaternion(axes)


def motion(body: BodyPhysics) -> dict[str, Any]:
    """The rigid body's motion properties (shared by OMI and KHR, without ``type``)."""
    out: dict[str, Any] = {
        "centerOfMass": [0.0, 0.0, 0.0],
        "linearVelocity": [float(x) for x in body.linear_velocity],
        "angularVelocity": [float(x) for x in body.angular_velocity],
    }
    principal = principal_inertia(body.inertia)
    if np.isfinite(body.mass) and body.mass > 0 and principal is not None:
        out["mass"] = float(body.mass)
        out["inertiaDiagonal"], out["inertiaOrientation"] = principal
    return out


def usable(shapes: Sequence[ConvexPiece]) -> list[ConvexPiece]:
    """The shapes with at least one triangle (an empty one cannot be a convex shape)."""
    return [s for s in shapes if len(s.vertices) >= 3 and len(s.triangles) >= 1]


def shape_arrays(
    shape: ConvexPiece, origin: FloatArray
) -> tuple[NDArray[np.float32], NDArray[np.uint32]]:
    """A shape's vertices relative to ``origin`` (float32) and triangles (uint32)."""
    pos = (np.asarray(shape.vertices, dtype=np.float64) - origin).astype(np.float32)
    tri = np.ascontiguousarray(shape.triangles, dtype=np.uint32).reshape(-1, 3)
    return np.ascontiguousarray(pos), tri


@dataclass
class _Body:
    node: dict[str, Any]
    physics: BodyPhysics
    origin: FloatArray


class PhysicsWriter:
    """Collects the bodies of a GLB's nodes (:meth:`add`), then writes their shape meshes,
    collider nodes and extensions into the document (:meth:`finish`)."""

    def __init__(self, builder: Builder) -> None:
        self._b = builder
        self._bodies: list[_Body] = []

    def add(self, gl_node: dict[str, Any], physics: BodyPhysics | None, origin: object) -> None:
        """Make ``gl_node`` (placed at ``origin``) a rigid body with ``physics``."""
        if physics is not None:
            self._bodies.append(_Body(gl_node, physics, np.asarray(origin, dtype=np.float64)))

    def finish(self, doc: dict[str, Any]) -> None:
        """Append shape meshes and collider / shape-data nodes to ``doc`` (after its
        existing nodes and meshes) and declare the extensions."""
        if not self._bodies:
            return
        nodes: list[dict[str, Any]] = doc.setdefault("nodes", [])
        meshes: list[dict[str, Any]] = doc.setdefault("meshes", [])
        shapes: list[dict[str, Any]] = []
        data_nodes: list[dict[str, Any]] = []
        colliders: list[dict[str, Any]] = []
        n_colliders = sum(len(usable(body.physics.shapes)) for body in self._bodies)
        first_collider, first_data = len(nodes), len(nodes) + n_colliders
        for body in self._bodies:
            name = str(body.node.get("name", "body"))
            children = []
            for k, shape in enumerate(usable(body.physics.shapes)):
                s = len(shapes)
                meshes.append(self._shape_mesh(f"{name}_shape_{k}", shape, body.origin))
                shapes.append({"type": "convex", "convex": {"mesh": len(meshes) - 1}})
                data_nodes.append({"name": f"{name}_shape_{k}", "mesh": len(meshes) - 1})
                children.append(first_collider + s)
                colliders.append(_collider(f"{name}_collider_{k}", s, first_data + s))
            _make_body(body.node, motion(body.physics), children)
        nodes += colliders + data_nodes
        used = [KHR_BODIES, OMI_BODY] + ([OMI_SHAPE] if shapes else [])
        doc["extensionsUsed"] = sorted({*doc.get("extensionsUsed", []), *used})
        if shapes:
            doc.setdefault("extensions", {})[OMI_SHAPE] = {"shapes": shapes}

    def _shape_mesh(self, name: str, shape: ConvexPiece, origin: FloatArray) -> dict[str, Any]:
        """The glTF mesh of one convex shape: one triangle primitive, no material."""
        pos, tri = shape_arrays(shape, origin)
        bounds = np.stack([pos.min(axis=0), pos.max(axis=0)]).astype(np.float64)
        at = self._b.block(pos.reshape(-1).view(np.uint8))
        a_pos = self._b.accessor(at, len(pos), "VEC3", FLOAT, ARRAY_BUFFER, bounds)
        at = self._b.block(tri.reshape(-1).view(np.uint8))
        a_idx = self._b.accessor(at, tri.size, "SCALAR", UNSIGNED_INT, ELEMENT_ARRAY_BUFFER)
        primitive = {"attributes": {"POSITION": a_pos}, "indices": a_idx, "mode": TRIANGLES}
        return {"name": name, "primitives": [primitive]}


def _collider(name: str, shape: int, data_node: int) -> dict[str, Any]:
    """A collider child node: OMI shape index and KHR convex-hull geometry node."""
    return {
        "name": name,
        "extensions": {
            OMI_BODY: {"collider": {"shape": shape}},
            KHR_BODIES: {"collider": {"geometry": {"node": data_node, "convexHull": True}}},
        },
    }


def _make_body(gl_node: dict[str, Any], props: dict[str, Any], children: Sequence[int]) -> None:
    """Give ``gl_node`` its motion (OMI and KHR) and collider children."""
    if children:
        gl_node["children"] = [*gl_node.get("children", []), *children]
    ext = gl_node.setdefault("extensions", {})
    ext[OMI_BODY] = {"motion": {"type": "dynamic", **props}}
    ext[KHR_BODIES] = {"motion": dict(props)}
