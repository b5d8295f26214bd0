"""Malformed, hostile and oversized inputs: each is refused with a precise one-line error."""

from __future__ import annotations

import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from cleave.cli import cli
from cleave.errors import MeshError, MeshFormatError, MeshLimitError
from cleave.prep import Limits, prepare_mesh
from tests.prep.conftest import CHEAP

TRI = b"v 0 0 0\nv 1 0 0\nv 0 1 0\n"
PLY_HEAD = (
    b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
    b"property float y\nproperty float z\nelement face 1\n"
    b"property list uchar int vertex_indices\nend_header\n"
)
GARBAGE = bytes(np.random.default_rng(7).integers(0, 256, 4096, dtype=np.uint8))


def _glb(json_chunk: bytes, declared: int | None = None) -> bytes:
    total = 12 + 8 + len(json_chunk)
    return (
        b"glTF"
        + struct.pack("<II", 2, declared or total)
        + struct.pack("<II", len(json_chunk), 0x4E4F534A)
        + json_chunk
    )


def _stl(count: int, triangles: list[list[float]]) -> bytes:
    body = b"".join(struct.pack("<12fH", 0, 0, 1, *t, 0) for t in triangles)
    return b"\0" * 80 + struct.pack("<I", count) + body


CASES: dict[str, tuple[bytes, str | None, type[MeshError], str]] = {
    "zero-byte file": (b"", "a.obj", MeshFormatError, "empty (0 bytes)"),
    "binary garbage, no name": (GARBAGE, None, MeshFormatError, "unrecognised mesh data"),
    "unknown extension": (TRI + b"f 1 2 3\n", "a.fbx", MeshFormatError, "unsupported mesh format"),
    "unknown media type": (TRI, "image/png", MeshFormatError, "unsupported media type"),
    "NaN coordinate": (b"v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "a.obj", MeshFormatError, "NaN"),
    "infinite coordinate": (
        b"v 0 0 inf\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        "a.obj",
        MeshFormatError,
        "infinity",
    ),
    "face index out of range": (TRI + b"f 1 2 9\n", "a.obj", MeshFormatError, "does not exist"),
    "negative index out of range": (
        TRI + b"f -1 -2 -9\n",
        "a.obj",
        MeshFormatError,
        "does not exist",
    ),
    "vertices but no faces": (TRI, "a.obj", MeshFormatError, "contains no triangles"),
    "text that is not a mesh": (
        b"hello\nworld\n",
        "a.obj",
        MeshFormatError,
        "contains no triangles",
    ),
    "non-numeric coordinate": (
        b"v 0 0 x\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        "a.obj",
        MeshFormatError,
        "malformed OBJ",
    ),
    "truncated binary STL": (
        _stl(10, [[0, 0, 0, 1, 0, 0, 0, 1, 0]]),
        "a.stl",
        MeshFormatError,
        "truncated binary STL",
    ),
    "STL huge triangle count header": (
        _stl(2**31, []),
        "a.stl",
        MeshFormatError,
        "header declares 2147483648",
    ),
    "STL shorter than its header": (b"\0" * 40, "a.stl", MeshFormatError, "header needs 84"),
    "STL with NaN vertex": (
        _stl(1, [[float("nan"), 0, 0, 1, 0, 0, 0, 1, 0]]),
        "a.stl",
        MeshFormatError,
        "NaN",
    ),
    "garbage named .stl": (GARBAGE, "a.stl", MeshFormatError, "truncated binary STL"),
    "PLY without end_header": (
        b"ply\nformat ascii 1.0\n",
        "a.ply",
        MeshFormatError,
        "no 'end_header'",
    ),
    "PLY huge header": (
        b"ply\n" + b"comment " + b"x" * 70000 + b"\nend_header\n",
        "a.ply",
        MeshFormatError,
        "over the 64 KiB limit",
    ),
    "PLY truncated body": (PLY_HEAD + b"\0" * 10, "a.ply", MeshFormatError, "malformed PLY"),
    "PLY index out of range": (
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        b"property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
        b"end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
        "a.ply",
        MeshFormatError,
        "references vertex 7",
    ),
    "GLB with garbage JSON": (
        _glb(b"{not json!!}"),
        "a.glb",
        MeshFormatError,
        "malformed glTF JSON",
    ),
    "truncated GLB": (
        _glb(b'{"asset":{"version":"2.0"}}', declared=10_000),
        "a.glb",
        MeshFormatError,
        "truncated GLB",
    ),
    "GLB shorter than its header": (b"glTF\x02\0\0\0", "a.glb", MeshFormatError, "header needs 20"),
    "glTF with an external buffer": (
        b'{"asset":{"version":"2.0"},"buffers":[{"byteLength":36,"uri":"missing.bin"}]}',
        "a.gltf",
        MeshFormatError,
        "external file 'missing.bin'",
    ),
    "glTF that is not JSON": (b"{ nope", "a.gltf", MeshFormatError, "malformed glTF JSON"),
    "only degenerate triangles": (
        TRI + b"f 1 1 2\nf 2 3 3\n",
        "a.obj",
        MeshError,
        "encloses no volume",
    ),
    "a single open triangle": (TRI + b"f 1 2 3\n", "a.obj", MeshError, "encloses no volume"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_is_refused_with_a_clear_message(case: str) -> None:
    data, name, kind, message = CASES[case]
    with pytest.raises(kind) as info:
        prepare_mesh(data, name, CHEAP)
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def test_a_triangle_soup_is_refused_quickly() -> None:
    import time

    rng = np.random.default_rng(5)
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in rng.random((36_000, 3))]
    lines += [f"f {3 * i + 1} {3 * i + 2} {3 * i + 3}" for i in range(12_000)]
    start = time.perf_counter()
    with pytest.raises(MeshError, match="falls apart into 12000 separate sheets"):
        prepare_mesh(("\n".join(lines) + "\n").encode(), "soup.obj", CHEAP)
    assert time.perf_counter() - start < 10


def test_file_size_limit_is_checked_first() -> None:
    with pytest.raises(MeshLimitError, match="over the limit of 100 bytes"):
        prepare_mesh(GARBAGE, None, type(CHEAP)(CHEAP.decomposition, Limits(max_file_bytes=100)))


def test_triangle_limit_is_checked_before_parsing() -> None:
    data = TRI + b"f 1 2 3\n" * 50
    params = type(CHEAP)(CHEAP.decomposition, Limits(max_triangles=10))
    with pytest.raises(MeshLimitError, match="50 triangles, over the limit of 10"):
        prepare_mesh(data, "a.obj", params)
    stl = _stl(1000, [[0, 0, 0, 1, 0, 0, 0, 1, 0]] * 1000)
    with pytest.raises(MeshLimitError, match="1000 triangles"):
        prepare_mesh(stl, "a.stl", params)


def test_bad_decomposition_parameters_are_refused() -> None:
    from cleave.prep import DecomposeParams, PrepareParams

    with pytest.raises(MeshError, match="max_vertices must be 4…255"):
        PrepareParams(decomposition=DecomposeParams(max_vertices=300))


@pytest.mark.parametrize(
    "case", ["zero-byte file", "binary garbage, no name", "truncated binary STL", "NaN coordinate"]
)
def test_cli_refuses_with_exit_1_and_one_line(tmp_path: Path, case: str) -> None:
    data, name, _kind, message = CASES[case]
    path = tmp_path / (name or "blob")
    path.write_bytes(data)
    for command in ("prepare", "info"):
        result = CliRunner().invoke(cli, ["mesh", command, str(path)])
        assert result.exit_code == 1, result.output
        assert result.stdout == ""
        assert result.stderr.startswith("cleave: error: ") and message in result.stderr
        assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr


def test_cli_process_prints_no_traceback(tmp_path: Path) -> None:
    path = tmp_path / "bad.ply"
    path.write_bytes(CASES["PLY truncated body"][0])
    exe = Path(sys.executable).with_name("cleave")
    proc = subprocess.run(
        [str(exe), "mesh", "prepare", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 1 and proc.stdout == ""
    assert proc.stderr.startswith("cleave: error: malformed PLY")
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
