"""Decoder of the ``application/vnd.cleave.fragments`` stream (see the API description).

Each frame: 4 ASCII bytes kind (HEAD, FRAG, TAIL, FAIL), u32 LE JSON length J, u32 LE
binary length B, then J bytes of UTF-8 JSON and B bytes of binary (a FRAG's GLB).
"""

from __future__ import annotations

import json
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from cleave_client._errors import StreamError

MEDIA_TYPE = "application/vnd.cleave.fragments"
PREFIX = struct.Struct("<4sII")
KINDS = ("HEAD", "FRAG", "TAIL", "FAIL")


@dataclass(frozen=True)
class Frame:
    """One decoded frame."""

    kind: str
    meta: dict[str, Any]
    binary: bytes


class FrameDecoder:
    """Feed bytes as they arrive; get whole frames back."""

    def __init__(self) -> None:
        self._buf = bytearray()

    def feed(self, data: bytes) -> Iterator[Frame]:
        """Frames completed by ``data``."""
        self._buf += data
        while len(self._buf) >= PREFIX.size:
            raw, jlen, blen = PREFIX.unpack_from(self._buf)
            kind = raw.decode("ascii", "replace")
            if kind not in KINDS:
                raise StreamError(f"not a Cleave fragment stream (frame kind {raw!r})")
            end = PREFIX.size + jlen + blen
            if len(self._buf) < end:
                return
            try:
                meta = json.loads(bytes(self._buf[PREFIX.size : PREFIX.size + jlen]))
            except ValueError as exc:
                raise StreamError(f"malformed {kind} frame: {exc}") from None
            binary = bytes(self._buf[PREFIX.size + jlen : end])
            del self._buf[:end]
            yield Frame(kind, meta, binary)

    @property
    def pending(self) -> int:
        """Bytes received that do not yet form a whole frame."""
        return len(self._buf)
