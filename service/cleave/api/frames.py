"""The ``application/vnd.cleave.fragments`` stream: length-prefixed frames.

A response body is a sequence of frames, each::

    offset  size  field
    0       4     kind: ASCII  b"HEAD" | b"FRAG" | b"TAIL" | b"FAIL"
    4       4     J: length of the JSON part, unsigned 32-bit little-endian
    8       4     B: length of the binary part, unsigned 32-bit little-endian
    12      J     JSON part: one UTF-8 JSON object
    12+J    B     binary part (FRAG: the fragment as GLB; otherwise empty)

Order: exactly one ``HEAD`` first (``schema``, ``version``, the mesh, pattern and result
IDs, ``cells`` in the pattern, and ``fragments`` when already known), then one ``FRAG``
per fragment in a deterministic order (JSON: the fragment's metadata, ``schema`` 2 — ID,
cell, parent, volume, mass, centre of mass, inertia tensor and its principal form
``inertia_diagonal`` + ``inertia_orientation`` (quaternion x, y, z, w), velocities, bonds,
and ``hulls``: the compound collision shape, any number of convex pieces, each
``vertices`` relative to the centre of mass and outward ``triangles``; the GLB carries the
same body as ``OMI_physics_body`` / ``OMI_physics_shape``), then either one ``TAIL``
(``status`` ``"ok"``, the fragment count, ``timings`` in seconds) or, if the fracture fails after
the response started, one ``FAIL`` whose JSON is an RFC 9457 problem object. Nothing
follows ``TAIL`` or ``FAIL``; a stream that ends without either was cut off.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, Literal

from cleave_geometry.canonical import canonical_json

MEDIA_TYPE = "application/vnd.cleave.fragments"
SCHEMA = "cleave.fragments"
VERSION = 1
PREFIX = struct.Struct("<4sII")
MAX_JSON = 64 * 1024 * 1024

FrameKind = Literal["HEAD", "FRAG", "TAIL", "FAIL"]
KINDS: tuple[FrameKind, ...] = ("HEAD", "FRAG", "TAIL", "FAIL")


def encode(kind: FrameKind, meta: dict[str, Any], binary: bytes = b"") -> bytes:
    """One frame."""
    if kind not in KINDS:
        raise ValueError(f"unknown frame kind {kind!r}")
    body = canonical_json(meta)
    return PREFIX.pack(kind.encode("ascii"), len(body), len(binary)) + body + binary


def header(**fields: Any) -> bytes:
    """The ``HEAD`` frame."""
    return encode("HEAD", {"schema": SCHEMA, "version": VERSION, **fields})


def fragment(meta: dict[str, Any], glb: bytes) -> bytes:
    """A ``FRAG`` frame."""
    return encode("FRAG", meta, glb)


def trailer(**fields: Any) -> bytes:
    """The ``TAIL`` frame."""
    return encode("TAIL", {"status": "ok", **fields})


def failure(problem: dict[str, Any]) -> bytes:
    """The ``FAIL`` frame carrying a problem object."""
    return encode("FAIL", problem)


@dataclass(frozen=True)
class Frame:
    """A decoded frame."""

    kind: FrameKind
    meta: dict[str, Any]
    binary: bytes


class FrameError(ValueError):
    """A malformed frame stream."""


class FrameDecoder:
    """Incremental decoder: :meth:`feed` bytes as they arrive, get whole frames back."""

    def __init__(self) -> None:
        self._buf = bytearray()

    def feed(self, data: bytes) -> Iterator[Frame]:
        """Frames completed by ``data``."""
        self._buf += data
        while len(self._buf) >= PREFIX.size:
            raw_kind, jlen, blen = PREFIX.unpack_from(self._buf)
            kind = raw_kind.decode("ascii", "replace")
            if kind not in KINDS or jlen > MAX_JSON:
                raise FrameError(f"bad frame prefix {bytes(self._buf[: PREFIX.size])!r}")
            end = PREFIX.size + jlen + blen
            if len(self._buf) < end:
                return
            meta = json.loads(bytes(self._buf[PREFIX.size : PREFIX.size + jlen]))
            binary = bytes(self._buf[PREFIX.size + jlen : end])
            del self._buf[:end]
            yield Frame(kind, meta, binary)

    @property
    def pending(self) -> int:
        """Bytes received that do not yet form a whole frame."""
        return len(self._buf)


def decode_all(data: bytes) -> list[Frame]:
    """Every frame of a complete stream."""
    decoder = FrameDecoder()
    frames = list(decoder.feed(data))
    if decoder.pending:
        raise FrameError(f"stream ends inside a frame ({decoder.pending} bytes left)")
    return frames
