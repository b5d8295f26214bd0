"""Standard glTF physics for fragment nodes: ``OMI_physics_body`` and ``OMI_physics_shape``.

Every fragment node becomes a dynamic rigid body that an engine builds without glue code:
the fragment node carries ``OMI_physics_body.motion`` (``dynamic``; mass, centre of mass,
principal inertia and its orientation, linear and angular velocity); each of its convex
collision shapes is a child node carrying ``OMI_physics_body.collider.shape``, an index
into the document-level ``OMI_physics_shape`` list, whose ``convex`` entries name a glTF
mesh (``POSITION`` + ``indices``, one primitive, no node draws it) holding the shape's
hull. Godot 4 imports this as a ``RigidBody3D`` with one ``CollisionShape3D`` per shape
(it reads ``inertiaDiagonal`` but not ``inertiaOrientation``).

``KHR_physics_rigid_bodies`` (the Khronos draft) is not written: its convex geometry must
name a *node* with a ``mesh``; in the scene that mesh would be drawn over the fragment,
and outside it (as the draft's samples do) Godot before 4.5 and Blender import such
orphan nodes anyway, drawing every hull. The draft's shape representation has also
changed twice, and no mainstream engine reads it yet.

Frame: the fragment node is translated to the centre of mass (no rotation, no scale), so
``centerOfMass`` is zero and the shapes' vertices, like the render mesh's, are relative
to it; child nodes have the identity transform. Axes and units are the mesh's own (glTF
reads them as +Y up, right-handed, metres); mass is ``density`` × volume in those units.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numba as nb
import numpy as np
from numpy.typing import NDArray

from cleave.prep.model import ConvexPiece

FloatArray = NDArray[np.float64]

OMI_BODY = "OMI_physics_body"
OMI_SHAPE = "OMI_physics_shape"

#: glTF constants used by the shape meshes.
FLOAT, UNSIGNED_INT = 5126, 5125
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
TRIANGLES = 4

#: Eigenvalues below this fraction of the largest are raised to it (a sliver's numerical
#: zero: OMI reads a zero moment as "compute it", other formats as infinite).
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
    """The GLB writer's binary chunk: blocks of bytes, and its views and accessors."""

    views: list[dict[str, Any]]
    accessors: list[dict[str, Any]]

    def block(self, data: NDArray[np.uint8]) -> int: ...


@nb.njit(cache=True, nogil=True)
def _quaternion(r: np.ndarray, out: np.ndarray) -> None:
    """The unit quaternion ``[x, y, z, w]`` (``w ≥ 0``) of rotation matrix ``r`` into
    ``out``. Row k of the symmetric matrix ``K`` (``K_kk = 1 + 2 r_kk - trace`` for x, y,
    z, ``1 + trace`` for w) is ``4 q_k q``; the row with the largest diagonal entry (the
    largest ``|q_k|``) is the best conditioned."""
    t = r[0, 0] + r[1, 1] + r[2, 2]
    a, b, c = r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]
    d, e, f = r[0, 1] + r[1, 0], r[0, 2] + r[2, 0], r[1, 2] + r[2, 1]
    kx, ky, kz, kw = 1 + 2 * r[0, 0] - t, 1 + 2 * r[1, 1] - t, 1 + 2 * r[2, 2] - t, 1 + t
    if kx >= ky and kx >= kz and kx >= kw:
        x, y, z, w = kx, d, e, a
    elif ky >= kz and ky >= kw:
        x, y, z, w = d, ky, f, b
    elif kz >= kw:
        x, y, z, w = e, f, kz, c
    else:
        x, y, z, w = a, b, c, kw
    scale = (-1.0 if w < 0 else 1.0) / np.sqrt(x * x + y * y + z * z + w * w)
    out[0], out[1], out[2], out[3] = x * scale, y * scale, z * scale, w * scale


@nb.njit(cache=True, nogil=True)
def _jacobi(a: np.ndarray, v: np.ndarray) -> None:
    """Diagonalise the symmetric 3×3 ``a`` in place by cyclic Jacobi rotations,
    accumulating them in ``v`` (starting from the identity): ``a₀ = v diag(a) vᵀ``."""
    for _sweep in range(64):
        off = a[0, 1] ** 2 + a[0, 2] ** 2 + a[1, 2] ** 2
        if off == 0.0 or off <= 1e-36 * (a[0, 0] ** 2 + a[1, 1] ** 2 + a[2, 2] ** 2):
            return
        for pair in range(3):
            p, q = (0, 0, 1)[pair], (1, 2, 2)[pair]
            if a[p, q] == 0.0:
                continue
            theta = (a[q, q] - a[p, p]) / (2.0 * a[p, q])
            t = 1.0 / (abs(theta) + np.sqrt(theta * theta + 1.0))
            if theta < 0:
                t = -t
            c = 1.0 / np.sqrt(t * t + 1.0)
            s = t * c
            for k in range(3):  # a <- a J (columns p, q)
                akp, akq = a[k, p], a[k, q]
                a[k, p], a[k, q] = c * akp - s * akq, s * akp + c * akq
            for k in range(3):  # a <- Jᵀ a (rows p, q)
                apk, aqk = a[p, k], a[q, k]
                a[p, k], a[q, k] = c * apk - s * aqk, s * apk + c * aqk
            for k in range(3):
                vkp, vkq = v[k, p], v[k, q]
                v[k, p], v[k, q] = c * vkp - s * vkq, s * vkp + c * vkq


@nb.njit(cache=True, nogil=True)
def _axes(m: np.ndarray, moments: np.ndarray, axes: np.ndarray) -> None:
    """Eigen-decomposition of the symmetric ``m`` into ascending ``moments`` and the
    columns of ``axes``: the first two with their largest-magnitude component positive,
    the third their cross product (a proper rotation)."""
    a = m.copy()
    v = np.eye(3)
    _jacobi(a, v)
    order = [0, 1, 2]  # ascending moments (a stable sort of three)
    for i in range(1, 3):
        j = i
        while j > 0 and a[order[j], order[j]] < a[order[j - 1], order[j - 1]]:
            order[j], order[j - 1] = order[j - 1], order[j]
            j -= 1
    for c in range(2):
        src = order[c]
        big = 0
        for j in range(1, 3):
            if abs(v[j, src]) > abs(v[big, src]):
                big = j
        sign = -1.0 if v[big, src] < 0 else 1.0
        for j in range(3):
            axes[j, c] = sign * v[j, src]
    axes[0, 2] = axes[1, 0] * axes[2, 1] - axes[2, 0] * axes[1, 1]
    axes[1, 2] = axes[2, 0] * axes[0, 1] - axes[0, 0] * axes[2, 1]
    axes[2, 2] = axes[0, 0] * axes[1, 1] - axes[1, 0] * axes[0, 1]
    for j in range(3):
        moments[j] = a[order[j], order[j]]


@nb.njit(cache=True, nogil=True)
def _principal_kernel(tensors: np.ndarray) -> Any:
    """:func:`principal_many` of ``tensors`` (n, 3, 3)."""
    n = tensors.shape[0]
    moments = np.zeros((n, 3))
    quats = np.zeros((n, 4))
    ok = np.zeros(n, dtype=np.bool_)
    axes = np.zeros((3, 3))
    for i in range(n):
        m = np.empty((3, 3))
        scale = 0.0
        finite = True
        for j in range(3):
            for k in range(3):
                m[j, k] = 0.5 * (tensors[i, j, k] + tensors[i, k, j])
                finite = finite and np.isfinite(m[j, k])
                scale = max(scale, abs(m[j, k]))
        if not finite:
            quats[i, 3] = 1.0
            continue
        off = max(abs(m[0, 1]), abs(m[0, 2]), abs(m[1, 2]))
        if off <= _DIAGONAL * scale:
            for j in range(3):
                moments[i, j] = m[j, j]
                for k in range(3):
                    axes[j, k] = 1.0 if j == k else 0.0
        else:
            _axes(m, moments[i], axes)
        top = moments[i].max()
        ok[i] = scale > 0 and top > 0
        for j in range(3):
            moments[i, j] = max(moments[i, j], _MIN_MOMENT * top)
        _quaternion(axes, quats[i])
    return moments, quats, ok


def principal_many(inertia: FloatArray) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """Principal moments (n, 3), the quaternions ``[x, y, z, w]`` (n, 4) rotating the
    principal axes into the node's axes (``I = R diag(d) Rᵀ``) of tensors (n, 3, 3), and
    which of them have any (a zero or non-finite tensor has none). Conventions
    (deterministic): an axis-aligned tensor keeps its axes (identity); otherwise the
    moments ascend, the first two axes have their largest-magnitude component positive,
    the third is their cross product, and the quaternion has ``w ≥ 0``. A moment below
    ``1e-12`` of the largest (a sliver's numerical zero) is raised to that."""
    tensors = np.ascontiguousarray(inertia, dtype=np.float64).reshape(-1, 3, 3)
    moments, quats, ok = _principal_kernel(tensors)
    return moments, quats, ok


def principal_inertia(inertia: FloatArray) -> tuple[list[float], list[float]] | None:
    """:func:`principal_many` of one tensor: ``(moments, quaternion)`` or ``None``."""
    moments, quats, ok = principal_many(np.asarray(inertia, dtype=np.float64)[None])
    if not ok[0]:
        return None
    diag: list[float] = moments[0].tolist()
    quat: list[float] = quats[0].tolist()
    return diag, quat


def usable(shapes: Sequence[ConvexPiece]) -> list[ConvexPiece]:
    """The shapes with at least one triangle (an empty one cannot be a convex shape)."""
    return [s for s in shapes if len(s.vertices) >= 3 and len(s.triangles) >= 1]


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
        """Append shape meshes and collider nodes to ``doc`` (after its existing nodes and
        meshes) and declare the extensions."""
        if not self._bodies:
            return
        nodes: list[dict[str, Any]] = doc.setdefault("nodes", [])
        meshes: list[dict[str, Any]] = doc.setdefault("meshes", [])
        shapes = [usable(body.physics.shapes) for body in self._bodies]
        accessors = self._shape_accessors(shapes)
        first_collider, first_mesh = len(nodes), len(meshes)
        props = _motions([body.physics for body in self._bodies])
        colliders, omi_shapes = [], []
        s = 0
        for body, pieces, motion in zip(self._bodies, shapes, props, strict=True):
            name = str(body.node.get("name", "body"))
            for k in range(len(pieces)):
                a_pos, a_idx = accessors[s]
                primitive = {"attributes": {"POSITION": a_pos}, "indices": a_idx, "mode": TRIANGLES}
                meshes.append({"name": f"{name}_shape_{k}", "primitives": [primitive]})
                omi_shapes.append({"type": "convex", "convex": {"mesh": first_mesh + s}})
                colliders.append(
                    {
                        "name": f"{name}_collider_{k}",
                        "extensions": {OMI_BODY: {"collider": {"shape": s}}},
                    }
                )
                s += 1
            children = range(first_collider + s - len(pieces), first_collider + s)
            _make_body(body.node, motion, children)
        nodes += colliders
        used = [OMI_BODY] + ([OMI_SHAPE] if omi_shapes else [])
        doc["extensionsUsed"] = sorted({*doc.get("extensionsUsed", []), *used})
        if omi_shapes:
            doc.setdefault("extensions", {})[OMI_SHAPE] = {"shapes": omi_shapes}

    def _shape_accessors(self, shapes: list[list[ConvexPiece]]) -> list[tuple[int, int]]:
        """Every shape's positions (relative to its body's origin, float32, with bounds)
        and triangle indices as accessors into two shared views; their indices."""
        flat = [
            (np.asarray(p.vertices, dtype=np.float64) - body.origin, p.triangles)
            for body, pieces in zip(self._bodies, shapes, strict=True)
            for p in pieces
        ]
        if not flat:
            return []
        counts = np.array([len(v) for v, _ in flat])
        sizes = np.array([3 * len(t) for _, t in flat])
        pos = np.concatenate([v for v, _ in flat]).astype(np.float32)
        idx = np.concatenate([np.asarray(t, dtype=np.uint32).reshape(-1) for _, t in flat])
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        lo = np.minimum.reduceat(pos, starts).tolist()
        hi = np.maximum.reduceat(pos, starts).tolist()
        v_pos = self._view(pos.reshape(-1).view(np.uint8), ARRAY_BUFFER, 12)
        v_idx = self._view(idx.view(np.uint8), ELEMENT_ARRAY_BUFFER)
        i_starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).tolist()
        out = []
        acc = self._b.accessors
        for k, (count, size) in enumerate(zip(counts.tolist(), sizes.tolist(), strict=True)):
            acc.append(
                {
                    "bufferView": v_pos,
                    "byteOffset": 12 * int(starts[k]),
                    "componentType": FLOAT,
                    "count": count,
                    "type": "VEC3",
                    "min": lo[k],
                    "max": hi[k],
                }
            )
            acc.append(
                {
                    "bufferView": v_idx,
                    "byteOffset": 4 * i_starts[k],
                    "componentType": UNSIGNED_INT,
                    "count": size,
                    "type": "SCALAR",
                }
            )
            out.append((len(acc) - 2, len(acc) - 1))
        return out

    def _view(self, data: NDArray[np.uint8], target: int, stride: int = 0) -> int:
        """A buffer view over ``data`` (appended to the binary chunk), shared by several
        accessors (vertex attributes then need their ``stride``); its index."""
        at = self._b.block(data)
        view = {"buffer": 0, "byteOffset": at, "byteLength": int(data.nbytes), "target": target}
        if stride:
            view["byteStride"] = stride
        self._b.views.append(view)
        return len(self._b.views) - 1


def _motions(bodies: Sequence[BodyPhysics]) -> list[dict[str, Any]]:
    """Each body's ``motion``: dynamic, mass and principal inertia (left out, for the
    engine to compute, when not positive), zero centre of mass (the node is at it),
    velocities."""
    moments, quats, ok = principal_many(np.array([b.inertia for b in bodies]).reshape(-1, 3, 3))
    out = []
    for body, d, q, good in zip(bodies, moments.tolist(), quats.tolist(), ok.tolist(), strict=True):
        props: dict[str, Any] = {
            "type": "dynamic",
            "centerOfMass": [0.0, 0.0, 0.0],
            "linearVelocity": [float(x) for x in body.linear_velocity],
            "angularVelocity": [float(x) for x in body.angular_velocity],
        }
        if good and math.isfinite(body.mass) and body.mass > 0:
            props |= {"mass": float(body.mass), "inertiaDiagonal": d, "inertiaOrientation": q}
        out.append(props)
    return out


def _make_body(gl_node: dict[str, Any], motion: dict[str, Any], children: Sequence[int]) -> None:
    """Give ``gl_node`` its motion and collider children."""
    if children:
        gl_node["children"] = [*gl_node.get("children", []), *children]
    gl_node.setdefault("extensions", {})[OMI_BODY] = {"motion": motion}
