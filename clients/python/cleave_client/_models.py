"""What the client returns beyond the OpenAPI schemas: the fragment stream's frames
(fragment metadata, HEAD, TAIL), stored results, and the fragments themselves.

The description leaves these objects open (``_openapi.py`` has the rest); their keys are
spelled out here, as the TypeScript client's ``types.ts`` does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NotRequired, TypedDict, cast

from cleave_client._errors import StreamError
from cleave_client._frames import Frame


class Bond(TypedDict):
    """A neighbouring fragment and the area of the face they share."""

    fragment: str
    area: float


class Hull(TypedDict):
    """One convex collision shape of a fragment's compound: vertices relative to the
    centre of mass, outward triangles (indices into ``vertices``)."""

    vertices: list[list[float]]
    triangles: list[list[int]]


@dataclass(frozen=True)
class ConvexShape:
    """One convex collision shape, typed: vertices relative to the centre of mass (mesh
    axes and units) and outward triangles."""

    vertices: tuple[tuple[float, float, float], ...]
    triangles: tuple[tuple[int, int, int], ...]

    @classmethod
    def from_json(cls, hull: Hull) -> ConvexShape:
        """A shape from its metadata JSON (refusing a malformed one)."""
        try:
            vertices = tuple((float(x), float(y), float(z)) for x, y, z in hull["vertices"])
            triangles = tuple((int(a), int(b), int(c)) for a, b, c in hull["triangles"])
        except (KeyError, TypeError, ValueError) as exc:
            raise StreamError(f"malformed collision shape in fragment metadata: {exc}") from exc
        if any(not 0 <= i < len(vertices) for t in triangles for i in t):
            raise StreamError("a collision shape's triangle names a vertex it does not have")
        return cls(vertices, triangles)


class FragmentMeta(TypedDict):
    """One fragment's metadata: a FRAG frame's JSON, or ``GET /v1/fragments/{id}``."""

    schema: int
    id: str
    #: the mesh or fragment it was cut from
    parent_id: str
    #: the pattern cell it came from (-1 for a piece outside every cell: see ``remainder``)
    cell: int
    island: int
    remainder: bool
    merged_cells: list[int]
    triangles: int
    volume: float
    mass: float
    center_of_mass: list[float]
    #: about the centre of mass, mesh axes
    inertia: list[list[float]]
    #: principal moments and the quaternion [x, y, z, w] rotating the principal axes into
    #: the mesh axes (inertia = R diag(moments) R^T), as OMI_physics_body writes them
    inertia_diagonal: list[float]
    inertia_orientation: list[float]
    exterior_area: float
    interior_area: float
    interior_material: int
    linear_velocity: list[float]
    angular_velocity: list[float]
    bonds: list[Bond]
    #: the compound collision shape: any number of convex pieces
    hulls: list[Hull]
    #: the stored result it belongs to (``GET /v1/fragments/{id}`` only)
    result_id: NotRequired[str]


class StreamHeader(TypedDict):
    """The HEAD frame of a fracture stream."""

    schema: str
    version: int
    mesh: str
    pattern: str
    #: the stored result's ID (for ``download_result``)
    result: str
    #: cells in the pattern
    cells: int
    #: the fragment count, when already known (a cached result)
    fragments: NotRequired[int]
    cached: NotRequired[bool]


class StreamTrailer(TypedDict):
    """The TAIL frame of a fracture stream."""

    status: str
    fragments: int
    #: seconds from the request to the first and the last fragment
    timings: NotRequired[dict[str, float]]
    cached: NotRequired[bool]


class ResultInfo(TypedDict):
    """A stored result (``GET /v1/results/{id}``): its fragment IDs and engine summary."""

    id: str
    fragments: list[str]
    pattern_id: NotRequired[str]
    request: NotRequired[dict[str, Any]]
    engine: NotRequired[dict[str, Any]]
    timings: NotRequired[dict[str, float]]


@dataclass(frozen=True)
class Fragment:
    """One fragment: its metadata (ID, cell, mass properties, hulls, bonds, velocities)
    and its GLB."""

    meta: FragmentMeta
    glb: bytes

    @property
    def id(self) -> str:
        """The fragment's ID (fracture it again with ``fracture_fragment``)."""
        return str(self.meta["id"])

    @property
    def parent_id(self) -> str | None:
        """The mesh or fragment it was cut from."""
        value = self.meta.get("parent_id")
        return None if value is None else str(value)

    @property
    def volume(self) -> float:
        """Its volume."""
        return float(self.meta["volume"])

    @property
    def mass(self) -> float:
        """Its mass."""
        return float(self.meta["mass"])

    @property
    def center_of_mass(self) -> tuple[float, float, float]:
        """Its centre of mass (mesh coordinates): the origin of its shapes and GLB node."""
        x, y, z = self.meta["center_of_mass"]
        return float(x), float(y), float(z)

    @property
    def inertia_diagonal(self) -> tuple[float, float, float]:
        """Its principal moments of inertia (about the centre of mass)."""
        a, b, c = self.meta["inertia_diagonal"]
        return float(a), float(b), float(c)

    @property
    def inertia_orientation(self) -> tuple[float, float, float, float]:
        """The quaternion ``(x, y, z, w)`` of its principal axes in the mesh axes."""
        x, y, z, w = self.meta["inertia_orientation"]
        return float(x), float(y), float(z), float(w)

    @property
    def linear_velocity(self) -> tuple[float, float, float]:
        """Its suggested initial velocity."""
        x, y, z = self.meta["linear_velocity"]
        return float(x), float(y), float(z)

    @property
    def angular_velocity(self) -> tuple[float, float, float]:
        """Its suggested initial angular velocity (radians per second, mesh axes)."""
        x, y, z = self.meta["angular_velocity"]
        return float(x), float(y), float(z)

    @property
    def shapes(self) -> tuple[ConvexShape, ...]:
        """Its compound collision shape: the convex pieces, vertices relative to the
        centre of mass."""
        return tuple(ConvexShape.from_json(h) for h in self.meta.get("hulls", []))


@dataclass
class StreamState:
    """Header and trailer of a fracture stream, filled in as frames arrive."""

    header: StreamHeader | None = None
    trailer: StreamTrailer | None = None
    fragments: int = 0

    @property
    def result_id(self) -> str | None:
        """The stored result's ID (for ``download_result``)."""
        value = None if self.header is None else self.header.get("result")
        return None if value is None else str(value)

    def accept(self, frame: Frame) -> Fragment | None:
        """Apply one frame; a fragment to hand out, or ``None``."""
        if frame.kind == "HEAD":
            if self.header is not None:
                raise StreamError("second HEAD frame in the stream")
            self.header = cast(StreamHeader, frame.meta)
            return None
        if self.header is None:
            raise StreamError(f"stream starts with {frame.kind}, not HEAD")
        if self.trailer is not None:
            raise StreamError(f"{frame.kind} frame after TAIL")
        if frame.kind == "FRAG":
            self.fragments += 1
            return Fragment(cast(FragmentMeta, frame.meta), frame.binary)
        if frame.kind == "TAIL":
            self.trailer = cast(StreamTrailer, frame.meta)
            return None
        detail = frame.meta.get("detail", "the fracture failed")
        raise StreamError(f"fracture failed mid-stream: {detail}", frame.meta)
