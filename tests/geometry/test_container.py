"""The shared building blocks: the binary container, canonical JSON and the atomic write."""

from __future__ import annotations

import hashlib
import json
import os
import stat
import struct
from pathlib import Path

import numpy as np
import pytest

from cleave_geometry.atomic import write_atomic
from cleave_geometry.canonical import canonical_json, content_id
from cleave_geometry.container import ArraySpec, ContainerFormat, pack, read_header, unpack


class ToyFormatError(ValueError):
    pass


class ToyValueError(ValueError):
    pass


TOY = ContainerFormat(
    magic=b"CLVTOY\r\n",
    version=3,
    name="cleave.toy",
    arrays=(ArraySpec("points", "<f8", (3,)), ArraySpec("ids", "<i4"), ArraySpec("raw", "|u1")),
    max_header=1 << 12,
    what="toy",
    format_error=ToyFormatError,
    value_error=ToyValueError,
    version_hint="; make it again",
)


def _values() -> dict[str, np.ndarray]:
    return {
        "points": np.arange(15, dtype=np.float64).reshape(5, 3) / 7,
        "ids": np.array([3, -1, 7], dtype=np.int64),  # converted to <i4
        "raw": np.frombuffer(b"hello", dtype=np.uint8),
    }


def test_pack_writes_the_documented_layout_and_unpack_round_trips() -> None:
    data = pack(TOY, {"format": "cleave.toy", "note": "é"}, _values())
    magic, version, hlen = struct.unpack_from("<8sII", data, 0)
    assert (magic, version) == (b"CLVTOY\r\n", 3)
    assert data[-32:] == hashlib.sha256(data[:-32]).digest()
    hjson = data[16 : 16 + hlen]
    assert hjson == canonical_json(json.loads(hjson))  # canonical, ASCII
    start = 16 + hlen + (-(16 + hlen) % 8)
    assert data[16 + hlen : start] == b"\0" * (start - 16 - hlen)
    header, arrays = unpack(TOY, data)
    assert header["note"] == "é" and header == read_header(TOY, data)
    assert [e["name"] for e in header["arrays"]] == ["points", "ids", "raw"]
    assert all(e["offset"] % 8 == 0 for e in header["arrays"])
    for name, want in _values().items():
        assert np.array_equal(arrays[name], want)
        assert not arrays[name].flags.writeable
    assert arrays["ids"].dtype == np.dtype("<i4")
    assert pack(TOY, {"format": "cleave.toy", "note": "é"}, _values()) == data  # canonical


def test_defects_raise_the_formats_error_with_its_name() -> None:
    data = pack(TOY, {"format": "cleave.toy"}, _values())
    with pytest.raises(ToyFormatError, match="not a toy file: too short"):
        unpack(TOY, data[:20])
    with pytest.raises(ToyFormatError, match="bad magic"):
        unpack(TOY, b"XXXXXXXX" + data[8:])
    newer = bytearray(data)
    newer[8:12] = struct.pack("<I", 4)
    with pytest.raises(ToyFormatError, match=r"version 4 is not supported.*; make it again"):
        unpack(TOY, bytes(newer))
    flipped = bytearray(data)
    flipped[-40] ^= 1
    with pytest.raises(ToyFormatError, match="checksum mismatch"):
        unpack(TOY, bytes(flipped))
    with pytest.raises(ToyFormatError, match="does not describe a cleave.toy"):
        unpack(TOY, pack(TOY, {"format": "other"}, _values()))
    with pytest.raises(ToyValueError, match="toy metadata is not finite JSON"):
        pack(TOY, {"format": "cleave.toy", "x": float("nan")}, _values())


def _forge(data: bytes, edit: object) -> bytes:
    """Rewrite the header of ``data`` (``edit(header)``), keeping the arrays in place."""
    hlen = struct.unpack_from("<I", data, 12)[0]
    start = 16 + hlen + (-(16 + hlen) % 8)
    header = json.loads(data[16 : 16 + hlen])
    edit(header)  # type: ignore[operator]
    hjson = canonical_json(header)
    head = struct.pack("<8sII", TOY.magic, TOY.version, len(hjson)) + hjson
    head += b"\0" * (-len(head) % 8)
    body = head + data[start:-32]
    return body + hashlib.sha256(body).digest()


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda h: h["arrays"].pop(), "bad array table"),
        (lambda h: h["arrays"][1].update(dtype="<i8"), r"expected 'ids' \(<i4\)"),
        (lambda h: h["arrays"][0].update(shape=[5, 2]), "'points' has a bad shape"),
        (lambda h: h["arrays"][1].update(shape=[3, 1]), "'ids' has a bad shape"),
        (lambda h: h["arrays"][1].update(offset=4), "'ids' has a bad shape or offset"),
        (lambda h: h["arrays"][2].update(offset=1 << 20), "'raw' runs past the end"),
    ],
)
def test_forged_array_tables_are_refused(edit: object, message: str) -> None:
    data = pack(TOY, {"format": "cleave.toy"}, _values())
    assert unpack(TOY, _forge(data, lambda h: None))[0] == read_header(TOY, data)
    with pytest.raises(ToyFormatError, match=message):
        unpack(TOY, _forge(data, edit))


def test_canonical_json_bytes_and_ids() -> None:
    obj = {"b": [1, 2.5, None], "a": "é", "c": {"z": True, "y": "x"}}
    want = json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False).encode()
    assert canonical_json(obj) == want == b'{"a":"\\u00e9","b":[1,2.5,null],"c":{"y":"x","z":true}}'
    assert canonical_json(obj, spaced=True) == json.dumps(obj, sort_keys=True).encode()
    assert content_id("x_", obj) == "x_" + hashlib.sha256(want).hexdigest()[:32]
    assert len(content_id("x_", obj, 24)) == 26
    for bad in (float("nan"), float("inf"), [1.0, -float("inf")]):
        with pytest.raises(ValueError):
            canonical_json(bad)
        with pytest.raises(ValueError):
            canonical_json(bad, spaced=True)


def test_write_atomic_replaces_whole_files_with_the_asked_mode(tmp_path: Path) -> None:
    target = tmp_path / "a.bin"
    target.write_bytes(b"old")
    assert write_atomic(target, b"new") == target
    assert target.read_bytes() == b"new"
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~umask
    write_atomic(target, b"newer", mode=0o600, durable=False)
    assert target.read_bytes() == b"newer" and stat.S_IMODE(target.stat().st_mode) == 0o600
    write_atomic(str(tmp_path / "b.bin"), b"b", tmp_prefix=".tmp-")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.bin", "b.bin"]


def test_write_atomic_syncs_the_file_and_its_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    synced: list[bool] = []
    real = os.fsync

    def fsync(fd: int) -> None:
        synced.append(stat.S_ISDIR(os.fstat(fd).st_mode))
        real(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    write_atomic(tmp_path / "a.bin", b"x")
    assert synced == [False, True]
    synced.clear()
    write_atomic(tmp_path / "a.bin", b"y", durable=False)
    assert synced == []


def test_a_failed_write_leaves_the_old_file_and_no_temporary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "a.bin"
    target.write_bytes(b"old")

    def broken_replace(src: str, dst: str) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(OSError, match="No space left"):
        write_atomic(target, b"new")
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["a.bin"]
