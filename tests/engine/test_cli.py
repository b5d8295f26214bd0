"""`cleave fracture`: the GLB, the JSON summary, one-line refusals."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from cleave.cli import cli
from tests.conftest import mesh_path


@pytest.mark.slow  # prepares the cow on the fly
def test_cleave_fracture_writes_a_glb_and_a_json_summary(tmp_path: Path) -> None:
    out = tmp_path / "cow.glb"
    res = CliRunner().invoke(
        cli,
        [
            "fracture",
            str(mesh_path("cow.obj")),
            "--pattern",
            "uniform-64",
            "--impact",
            "0,0,0",
            "--direction",
            "0,0,1",
            "--scale",
            "2",
            "-o",
            str(out),
            "--json",
        ],
    )
    assert res.exit_code == 0, res.output
    summary = json.loads(res.output)
    assert summary["fragments"] > 5 and out.stat().st_size == summary["bytes"]
    assert abs(summary["volume"] - summary["mesh_volume"]) <= 1e-6 * summary["mesh_volume"]


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", "from cleave.cli import main; main()", *args],
        capture_output=True,
        text=True,
        check=False,
    )


@pytest.mark.slow  # fresh interpreters (tests/cli/test_exit_codes.py runs in-process)
def test_cleave_fracture_errors_are_one_line(tmp_path: Path) -> None:
    cow = str(mesh_path("cow.obj"))
    bad = _run(
        "fracture", cow, "--pattern", "no-such", "--impact", "0,0,0", "-o", str(tmp_path / "x.glb")
    )
    assert bad.returncode == 1 and bad.stderr.count("\n") == 1 and "no-such" in bad.stderr
    usage = _run(
        "fracture", cow, "--pattern", "uniform-64", "--impact", "0,0", "-o", str(tmp_path / "x.glb")
    )
    assert usage.returncode == 2 and usage.stderr.count("\n") == 1
    assert not (tmp_path / "x.glb").exists()
