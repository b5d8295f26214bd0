"""The binary container both Cleave file formats use: pattern files (``.cpat``,
``patterns/FORMAT.md``) and prepared meshes (``.cmesh``, ``service/cleave/prep/FORMAT.md``).

Layout, all integers little-endian::

    0   8 bytes   magic (one per format)
    8   u32       format version
    12  u32       header length H
    16  H bytes   header: canonical JSON (sorted keys, no spaces, ASCII), whose
                  ``"arrays"`` entry lists each array's name, dtype, shape and offset
    ..  padding   zero bytes up to a multiple of 8
    ..  arrays    each at its ``offset`` from the start of this data block (8-byte
                  aligned, zero-padded to a multiple of 8), C order, little-endian
    end 32 bytes  SHA-256 of every byte before it

A :class:`ContainerFormat` names the magic, version, header ``"format"`` name, the
arrays in file order and the errors a format raises; :func:`pack` writes a file and
:func:`unpack` checks one (magic, version, checksum, header, array table) and returns
its header and arrays (read-only views of the bytes). The bytes depend on the header
and the arrays only: equal inputs, equal files.
"""

from __future__ import annotations

import hashlib
import json
import struct
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, TypeGuard

import numpy as np
from numpy.typing import NDArray

from cleave_geometry.canonical import canonical_json

FIXED = struct.Struct("<8sII")
CHECKSUM_BYTES = 32
ALIGN = 8


@dataclass(frozen=True)
class ArraySpec:
    """One array of a format: its name, little-endian dtype and trailing shape (the
    array is ``(n, *tail)``; ``()``: one-dimensional)."""

    name: str
    dtype: str
    tail: tuple[int, ...] = ()


@dataclass(frozen=True)
class ContainerFormat:
    """What distinguishes one file format in the container."""

    magic: bytes
    version: int
    #: The header's ``"format"`` value.
    name: str
    #: The arrays, in file order.
    arrays: tuple[ArraySpec, ...]
    #: The largest header accepted, in bytes.
    max_header: int
    #: The file kind in messages ("pattern", "prepared-mesh").
    what: str
    #: Raised for a file that is not a valid file of this format.
    format_error: type[Exception]
    #: Raised when a header to write is not finite JSON.
    value_error: type[Exception]
    #: Appended to the message refusing another format version.
    version_hint: str = ""

    def __post_init__(self) -> None:
        if len(self.magic) != 8:
            raise ValueError("a container magic is 8 bytes")


def pack(fmt: ContainerFormat, header: Mapping[str, Any], values: Mapping[str, Any]) -> bytes:
    """The file of ``header`` (without ``"arrays"``, which is added) and the arrays
    ``values`` (one per :attr:`ContainerFormat.arrays`, converted to its dtype)."""
    blobs: list[bytes] = []
    table: list[dict[str, Any]] = []
    offset = 0
    for spec in fmt.arrays:
        arr = np.ascontiguousarray(values[spec.name], dtype=spec.dtype)
        raw = arr.tobytes()
        table.append(
            {"name": spec.name, "dtype": spec.dtype, "shape": list(arr.shape), "offset": offset}
        )
        blobs.append(raw + b"\0" * (-len(raw) % ALIGN))
        offset += len(blobs[-1])
    try:
        hjson = canonical_json({**header, "arrays": table})
    except ValueError as exc:
        raise fmt.value_error(f"{fmt.what} metadata is not finite JSON: {exc}") from exc
    head = FIXED.pack(fmt.magic, fmt.version, len(hjson)) + hjson
    head += b"\0" * (-len(head) % ALIGN)
    body = head + b"".join(blobs)
    return body + hashlib.sha256(body).digest()


def read_header(fmt: ContainerFormat, data: bytes) -> dict[str, Any]:
    """Check the magic, version and checksum of ``data`` and return its JSON header."""
    err, what = fmt.format_error, fmt.what
    if len(data) < FIXED.size + CHECKSUM_BYTES:
        raise err(f"not a {what} file: too short")
    magic, version, hlen = FIXED.unpack_from(data, 0)
    if magic != fmt.magic:
        raise err(f"not a Cleave {what} file (bad magic bytes)")
    if version != fmt.version:
        raise err(
            f"{what} format version {version} is not supported "
            f"(this build reads {fmt.version}){fmt.version_hint}"
        )
    if hlen > fmt.max_header or FIXED.size + hlen + CHECKSUM_BYTES > len(data):
        raise err(f"{what} file is truncated (header runs past the end)")
    if hashlib.sha256(memoryview(data)[:-CHECKSUM_BYTES]).digest() != data[-CHECKSUM_BYTES:]:
        raise err(f"{what} file is corrupted or truncated (checksum mismatch)")
    try:
        header = json.loads(bytes(data[FIXED.size : FIXED.size + hlen]).decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise err(f"{what} header is not valid JSON: {exc}") from exc
    if not isinstance(header, dict) or header.get("format") != fmt.name:
        raise err(f"{what} header does not describe a {fmt.name}")
    return header


def unpack(fmt: ContainerFormat, data: bytes) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
    """The header and arrays of a file (arrays: read-only views of ``data``, in the
    file's little-endian dtypes); raises ``fmt.format_error`` on any defect."""
    header = read_header(fmt, data)
    start = FIXED.size + FIXED.unpack_from(data, 0)[2]
    start += -start % ALIGN
    end = len(data) - CHECKSUM_BYTES
    err, what = fmt.format_error, fmt.what
    table = header.get("arrays")
    if not isinstance(table, list) or len(table) != len(fmt.arrays):
        raise err(f"{what} header has a bad array table")
    out: dict[str, NDArray[Any]] = {}
    for entry, spec in zip(table, fmt.arrays, strict=True):
        name, dtype = spec.name, spec.dtype
        shape, offset = _table_entry(fmt, spec, entry)
        count = int(np.prod(shape))
        if start + offset + count * np.dtype(dtype).itemsize > end:
            raise err(f"{what} array {name!r} runs past the end of the file")
        arr = np.frombuffer(data, dtype=dtype, count=count, offset=start + offset)
        out[name] = arr.reshape(shape)
    return header, out


def _table_entry(fmt: ContainerFormat, spec: ArraySpec, entry: Any) -> tuple[list[int], int]:
    """The shape and offset of ``spec``'s entry in a header's array table, checked."""
    err, what = fmt.format_error, fmt.what
    name, dtype = spec.name, spec.dtype
    if not isinstance(entry, dict) or entry.get("name") != name or entry.get("dtype") != dtype:
        raise err(f"{what} array table: expected {name!r} ({dtype})")
    shape = entry.get("shape")
    offset = entry.get("offset")
    if not _is_shape(shape, spec.tail) or not _is_offset(offset):
        raise err(f"{what} array {name!r} has a bad shape or offset")
    return shape, offset


def _is_shape(shape: Any, tail: tuple[int, ...]) -> TypeGuard[list[int]]:
    """True if ``shape`` is a list of sizes ``[n, *tail]``."""
    return (
        isinstance(shape, list)
        and len(shape) == 1 + len(tail)
        and all(isinstance(d, int) and d >= 0 for d in shape)
        and tuple(shape[1:]) == tail
    )


def _is_offset(offset: Any) -> TypeGuard[int]:
    """True if ``offset`` is a non-negative, aligned integer."""
    return isinstance(offset, int) and offset >= 0 and not offset % ALIGN


__all__ = ["ArraySpec", "ContainerFormat", "pack", "read_header", "unpack"]
