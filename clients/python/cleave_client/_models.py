"""What the client returns: fragments and the fracture stream's state."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from cleave_client._errors import StreamError
from cleave_client._frames import Frame


@dataclass(frozen=True)
class Fragment:
    """One fragment: its metadata (ID, cell, mass properties, hulls, bonds, velocities)
    and its GLB."""

    meta: dict[str, Any]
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

    header: dict[str, Any] = field(default_factory=dict)
    trailer: dict[str, Any] | None = None
    fragments: int = 0

    @property
    def result_id(self) -> str | None:
        """The stored result's ID (for ``download_result``)."""
        value = self.header.get("result")
        return None if value is None else str(value)

    def accept(self, frame: Frame) -> Fragment | None:
        """Apply one frame; a fragment to hand out, or ``None``."""
        if frame.kind == "HEAD":
            if self.header:
                raise StreamError("second HEAD frame in the stream")
            self.header = frame.meta
            return None
        if not self.header:
            raise StreamError(f"stream starts with {frame.kind}, not HEAD")
        if self.trailer is not None:
            raise StreamError(f"{frame.kind} frame after TAIL")
        if frame.kind == "FRAG":
            self.fragments += 1
            return Fragment(frame.meta, frame.binary)
        if frame.kind == "TAIL":
            self.trailer = frame.meta
            return None
        detail = frame.meta.get("detail", "the fracture failed")
        raise StreamError(f"fracture failed mid-stream: {detail}", frame.meta)
