"""The application/vnd.cleave.fragments frame format."""

from __future__ import annotations

import struct

import pytest

from cleave.api import frames


def _stream() -> bytes:
    return (
        frames.header(mesh="mesh_x", cells=3)
        + frames.fragment({"id": "frag_1", "cell": 0}, b"glTF\x02\x00\x00\x00binary")
        + frames.fragment({"id": "frag_2", "cell": 2}, b"")
        + frames.trailer(fragments=2, timings={"total": 0.5})
    )


def test_layout_is_documented_prefix() -> None:
    frame = frames.fragment({"a": 1}, b"xyz")
    kind, jlen, blen = struct.unpack_from("<4sII", frame)
    assert kind == b"FRAG" and blen == 3
    assert frame[12 : 12 + jlen] == b'{"a":1}'
    assert frame[12 + jlen :] == b"xyz"


def test_round_trip() -> None:
    got = frames.decode_all(_stream())
    assert [f.kind for f in got] == ["HEAD", "FRAG", "FRAG", "TAIL"]
    assert got[0].meta["schema"] == "cleave.fragments" and got[0].meta["version"] == 1
    assert got[1].binary.startswith(b"glTF") and got[1].meta["cell"] == 0
    assert got[3].meta == {"status": "ok", "fragments": 2, "timings": {"total": 0.5}}


def test_incremental_feed_byte_by_byte() -> None:
    data = _stream()
    decoder = frames.FrameDecoder()
    out = []
    for i in range(len(data)):
        out.extend(decoder.feed(data[i : i + 1]))
    assert [f.kind for f in out] == ["HEAD", "FRAG", "FRAG", "TAIL"]
    assert decoder.pending == 0


def test_failure_frame_carries_problem() -> None:
    problem = {"type": "urn:cleave:problem:x", "title": "t", "status": 422, "detail": "d"}
    (frame,) = frames.decode_all(frames.failure(problem))
    assert frame.kind == "FAIL" and frame.meta == problem


def test_truncated_and_foreign_streams() -> None:
    data = _stream()
    with pytest.raises(frames.FrameError, match="ends inside a frame"):
        frames.decode_all(data[:-3])
    with pytest.raises(frames.FrameError, match="bad frame prefix"):
        frames.decode_all(b"HTTP/1.1 200 OK\r\n\r\n")
    with pytest.raises(ValueError, match="unknown frame kind"):
        frames.encode("NOPE", {})  # type: ignore[arg-type]
