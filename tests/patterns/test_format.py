"""The pattern file: canonical bytes, content IDs, and refusal of damaged files."""

from __future__ import annotations

import hashlib
import json
import os
import struct
from pathlib import Path

import numpy as np
import pytest

from cleave_patterns import (
    PatternFormatError,
    PatternSpec,
    from_bytes,
    generate,
    is_pattern_id,
    load,
    pattern_id,
    save,
    to_bytes,
)
from cleave_patterns import format as fmt


@pytest.fixture(scope="module")
def data() -> bytes:
    return to_bytes(generate(PatternSpec.create("uniform", 12, seed=3)))


def _rewrite_header(data: bytes, edit: object) -> bytes:
    """Re-pack ``data`` with an edited header and a *valid* checksum (a forged file)."""
    _, version, hlen = struct.unpack_from("<8sII", data)
    header = json.loads(data[16 : 16 + hlen])
    edit(header)  # type: ignore[operator]
    start = 16 + hlen
    start += -start % 8
    arrays = data[start:-32]
    hjson = json.dumps(header, sort_keys=True, separators=(",", ":")).encode()
    head = struct.pack("<8sII", fmt.MAGIC, version, len(hjson)) + hjson
    head += b"\0" * (-len(head) % 8)
    body = head + arrays
    return body + hashlib.sha256(body).digest()


def _rewrite_array(data: bytes, name: str, change: object) -> bytes:
    """Re-pack ``data`` with one array changed in place and a valid checksum."""
    header = fmt.read_header(data)
    hlen = struct.unpack_from("<8sII", data)[2]
    start = 16 + hlen
    start += -start % 8
    entry = next(e for e in header["arrays"] if e["name"] == name)
    arr = np.frombuffer(
        data,
        dtype=entry["dtype"],
        count=int(np.prod(entry["shape"])),
        offset=start + entry["offset"],
    ).copy()
    change(arr)  # type: ignore[operator]
    raw = arr.tobytes()
    body = bytearray(data[:-32])
    body[start + entry["offset"] : start + entry["offset"] + len(raw)] = raw
    return bytes(body) + hashlib.sha256(bytes(body)).digest()


def test_round_trip_is_byte_identical(data: bytes) -> None:
    pattern = from_bytes(data)
    assert to_bytes(pattern) == data
    assert pattern.id == pattern_id(data)
    assert is_pattern_id(pattern.id)
    assert pattern.cell(0).faces[0].dtype == np.int32


def test_ids_are_content_hashes_stable_across_machines() -> None:
    # Golden value: the same spec must give this ID on any machine with the pinned stack.
    pattern = generate(PatternSpec.create("uniform", 8, seed=1))
    assert pattern.id == GOLDEN_UNIFORM_8_SEED_1
    assert pattern.id == "pat_" + hashlib.sha256(to_bytes(pattern)[:-32]).hexdigest()[:32]


GOLDEN_UNIFORM_8_SEED_1 = "pat_d5c8cc86eb35b9a11a27cc12265786da"


def test_save_is_atomic_and_leaves_no_temp_files(tmp_path: Path, data: bytes) -> None:
    target = tmp_path / "p.cpat"
    pattern = from_bytes(data)
    assert save(pattern, target) == pattern.id
    assert target.read_bytes() == data
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.cpat"]
    assert load(target).id == pattern.id


def test_failed_save_keeps_the_old_file(
    tmp_path: Path, data: bytes, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "p.cpat"
    target.write_bytes(b"old contents")

    def broken_replace(src: str, dst: str) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(OSError, match="No space left"):
        save(from_bytes(data), target)
    assert target.read_bytes() == b"old contents"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.cpat"]


@pytest.mark.parametrize("keep", [0, 5, 16, 100, 1000, -33, -1])
def test_truncated_files_are_refused(data: bytes, keep: int) -> None:
    with pytest.raises(PatternFormatError, match="too short|truncated|corrupted"):
        from_bytes(data[:keep])


@pytest.mark.parametrize("where", [0, 9, 20, 300, 2000, -40, -5])
def test_any_flipped_byte_is_detected(data: bytes, where: int) -> None:
    damaged = bytearray(data)
    damaged[where] ^= 0x40
    with pytest.raises(PatternFormatError):
        from_bytes(bytes(damaged))


@pytest.mark.parametrize(
    "foreign",
    [
        b"",
        b"\x89PNG\r\n\x1a\n" + b"\0" * 100,
        b'{"cells": []}' + b" " * 64,
        os.urandom(4096),
        b"CLVPAT\r\n" + b"\xff" * 60,
    ],
)
def test_foreign_files_are_refused(foreign: bytes) -> None:
    with pytest.raises(PatternFormatError):
        from_bytes(foreign)


def test_newer_format_versions_are_refused(data: bytes) -> None:
    forged = bytearray(data)
    forged[8:12] = struct.pack("<I", 2)
    with pytest.raises(PatternFormatError, match="version 2 is not supported"):
        from_bytes(bytes(forged))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda h: h.update(cells=13), "13 cells"),
        (lambda h: h.update(kind="nope"), "invalid spec"),
        (lambda h: h.update(format="other"), "does not describe"),
        (lambda h: h["arrays"][2].update(offset=10**9), "runs past the end"),
        (lambda h: h["arrays"][0].update(dtype="<f4"), "expected 'sites'"),
        (lambda h: h["arrays"].pop(), "bad array table"),
        (lambda h: h.update(generator="x"), "generator version"),
    ],
)
def test_forged_headers_with_valid_checksums_are_refused(
    data: bytes, edit: object, message: str
) -> None:
    with pytest.raises(PatternFormatError, match=message):
        from_bytes(_rewrite_header(data, edit))


@pytest.mark.parametrize(
    ("name", "change", "message"),
    [
        ("face_vertices", lambda a: a.__setitem__(0, 999), "vertex index out of range"),
        ("face_neighbors", lambda a: a.__setitem__(0, 50), "neighbour index out of range"),
        ("volumes", lambda a: a.__setitem__(0, a[0] * 1.01), "do not add up"),
        ("volumes", lambda a: a.__setitem__(1, -1.0), "non-positive volume"),
        ("vertices", lambda a: a.__setitem__(0, np.nan), "non-finite"),
        ("vertices", lambda a: a.__setitem__(0, a[0] + 0.01), "do not lie on their planes"),
        ("cell_face_offsets", lambda a: a.__setitem__(1, a[2] + 1), "inconsistent"),
        ("bond_areas", lambda a: a.__setitem__(0, a[0] + 1), "bond graph"),
    ],
)
def test_forged_arrays_with_valid_checksums_are_refused(
    data: bytes, name: str, change: object, message: str
) -> None:
    with pytest.raises(PatternFormatError, match=message):
        from_bytes(_rewrite_array(data, name, change))


def test_load_reports_the_path(tmp_path: Path) -> None:
    with pytest.raises(PatternFormatError, match="no such file"):
        load(tmp_path / "missing.cpat")
    with pytest.raises(PatternFormatError, match="is a directory"):
        load(tmp_path)
    bad = tmp_path / "bad.cpat"
    bad.write_bytes(b"hello")
    with pytest.raises(PatternFormatError, match="bad.cpat: not a pattern file"):
        load(bad)
