"""The CLI's documented exit codes (``cleave.cli._base.CleaveGroup``) on every command:
1 for a refused input, 2 for a usage error; either way one line on stderr and no output
(a bad ``CLEAVE_*`` variable for ``serve`` is in tests/api/test_config.py).

The inputs are made here (a tetrahedron, a file that is not a mesh), so no shared mesh
is needed and no case runs the engine."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from cleave.cli import cli

TETRAHEDRON = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"

#: (arguments, exit code, a phrase of the message). ``{tet}`` is a valid mesh, ``{junk}`` a
#: file that is neither a mesh nor a pattern, ``{empty}`` an empty folder, ``{out}`` the
#: output path (it must not exist afterwards), ``{missing}`` a path that does not exist.
CASES = [
    # refused input: well-formed commands whose input Cleave refuses
    pytest.param(
        ["pattern", "new", "--kind", "uniform", "--cells", "0", "-o", "{out}"],
        1,
        "cells must be",
        id="pattern-new-bad-cells",
    ),
    pytest.param(
        ["pattern", "info", "{junk}"], 1, "not a pattern file", id="pattern-info-not-a-pattern"
    ),
    pytest.param(
        ["pattern", "info", "{missing}"], 1, "no such file", id="pattern-info-no-such-file"
    ),
    pytest.param(["mesh", "info", "{junk}"], 1, "no triangles", id="mesh-info-not-a-mesh"),
    pytest.param(
        ["mesh", "prepare", "{junk}", "-o", "{out}"],
        1,
        "no triangles",
        id="mesh-prepare-not-a-mesh",
    ),
    pytest.param(
        ["fracture", "{tet}", "-p", "no-such", "--impact", "0,0,0", "-o", "{out}"],
        1,
        "no-such",
        id="fracture-unknown-pattern",
    ),
    pytest.param(
        ["variants", "build", "{junk}", "-p", "uniform-64", "-k", "2", "-o", "{out}"],
        1,
        "triangles",
        id="variants-build-not-a-mesh",
    ),
    pytest.param(
        ["variants", "pick", "{empty}", "--impact", "0,0,0"],
        1,
        "not a variant folder",
        id="variants-pick-not-a-folder",
    ),
    # usage errors: unknown commands and options, missing or malformed arguments
    pytest.param(["frobnicate"], 2, "No such command 'frobnicate'", id="unknown-command"),
    pytest.param(
        ["pattern", "new", "--kind", "uniform", "--cells", "5", "--bogus", "-o", "{out}"],
        2,
        "--bogus",
        id="pattern-new-unknown-option",
    ),
    pytest.param(["mesh", "info", "{missing}"], 2, "does not exist", id="mesh-info-no-such-file"),
    pytest.param(
        ["mesh", "prepare", "{tet}", "--max-pieces", "0", "-o", "{out}"],
        2,
        "--max-pieces",
        id="mesh-prepare-out-of-range",
    ),
    pytest.param(
        ["fracture", "{tet}", "-p", "uniform-64", "--impact", "0,0", "-o", "{out}"],
        2,
        "--impact",
        id="fracture-bad-vector",
    ),
    pytest.param(
        ["fracture", "{tet}", "-p", "uniform-64", "-o", "{out}"],
        2,
        "Missing option '--impact'",
        id="fracture-missing-option",
    ),
    pytest.param(
        ["variants", "build", "{tet}", "-p", "uniform-64", "-k", "0", "-o", "{out}"],
        2,
        "--count",
        id="variants-build-out-of-range",
    ),
    pytest.param(
        ["variants", "pick", "{empty}"],
        2,
        "Missing option '--impact'",
        id="variants-pick-missing-option",
    ),
    pytest.param(
        ["serve", "--engine-threads", "9"], 2, "--engine-threads", id="serve-out-of-range"
    ),
    pytest.param(["warm", "--bogus"], 2, "No such option '--bogus'", id="warm-unknown-option"),
]


@pytest.mark.parametrize(("args", "code", "message"), CASES)
def test_refused_input_exits_1_and_usage_errors_exit_2(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, args: list[str], code: int, message: str
) -> None:
    monkeypatch.setattr("uvicorn.run", lambda *a, **k: pytest.fail("the server started"))
    (tmp_path / "tet.obj").write_text(TETRAHEDRON, encoding="ascii")
    (tmp_path / "junk.obj").write_text("not a mesh\n", encoding="ascii")
    (tmp_path / "empty").mkdir()
    out = tmp_path / "out"
    paths = {
        "tet": tmp_path / "tet.obj",
        "junk": tmp_path / "junk.obj",
        "empty": tmp_path / "empty",
        "out": out,
        "missing": tmp_path / "missing",
    }
    res = CliRunner().invoke(cli, [a.format(**paths) for a in args])
    assert res.exit_code == code, res.stderr
    assert res.stderr.startswith("cleave: error: ") and res.stderr.count("\n") == 1, res.stderr
    assert message in res.stderr
    assert "Traceback" not in res.output
    assert not out.exists()


def test_help_and_version_exit_0() -> None:
    for args in (["--help"], ["--version"], ["fracture", "--help"], ["variants", "pick", "-h"]):
        res = CliRunner().invoke(cli, args)
        assert res.exit_code == 0 and res.stdout and not res.stderr, args
