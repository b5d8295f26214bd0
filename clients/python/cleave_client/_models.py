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
    """A convex collision hull: vertices relative to the centre of mass, triangles."""

    vertices: list[list[float]]
    triangles: list[list[int]]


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
    inertia: list[list[float]]
    exterior_area: float
    interior_area: float
    interior_material: int
    linear_velocity: list[float]
    angular_velocity: list[float]
    bonds: list[Bond]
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
