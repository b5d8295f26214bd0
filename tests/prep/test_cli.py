"""``cleave mesh info`` / ``cleave mesh prepare`` as a user runs them."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner, Result

from cleave.cli import cli
from cleave.prep import read_artifact
from tests.conftest import mesh_path


def run(*args: str) -> Result:
    return CliRunner().invoke(cli, list(args))


def test_info_json_reports_the_diagnosis_and_the_plan() -> None:
    result = run("mesh", "info", str(mesh_path("stanford-bunny.obj")), "--json")
    assert result.exit_code == 0, result.stderr
    info = json.loads(result.stdout)
    for key in (
        "vertices",
        "triangles",
        "bounds",
        "bodies",
        "boundary_loops",
        "boundary_edges",
        "non_manifold_edges",
        "degenerate_triangles",
        "winding_consistent",
        "self_intersections",
        "closed",
        "volume",
        "plan",
    ):
        assert key in info
    assert info["triangles"] == 69451 and info["boundary_loops"] == 5
    assert info["closed"] is False and info["volume"] is None
    assert info["plan"][0].startswith("filled 5 holes")
    assert set(info["actions"]) == {"boundary_loops"}
    assert "capped" in info["actions"]["boundary_loops"]


def test_info_text_on_a_flat_mesh_says_it_will_be_refused() -> None:
    result = run("mesh", "info", str(mesh_path("woody.obj")))
    assert result.exit_code == 0
    assert "refused: the mesh encloses no volume: it is flat" in result.stdout


def test_prepare_writes_the_artifact_and_info_reads_it(tmp_path: Path) -> None:
    out = tmp_path / "cow.cmesh"
    result = run(
        "mesh", "prepare", str(mesh_path("cow.obj")), "-o", str(out), "--json", "--max-pieces", "6"
    )
    assert result.exit_code == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["output"] == str(out) and summary["hulls"] <= 6
    assert summary["decomposition"]["coverage"] >= 0.999
    assert "excess" in summary["decomposition"]
    assert read_artifact(out).id == summary["id"]
    again = run("mesh", "info", str(out), "--json")
    info = json.loads(again.stdout)
    assert info["kind"] == "prepared" and info["id"] == summary["id"]
    assert info["decomposition"]["pieces"] == summary["decomposition"]["pieces"]
    text = run("mesh", "info", str(out)).stdout
    assert summary["id"] in text and "coverage" in text


def test_prepare_writes_to_the_current_directory_by_default(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    result = run("mesh", "prepare", str(mesh_path("suzanne.obj")), "--max-pieces", "4")
    assert result.exit_code == 0, result.stderr
    assert (tmp_path / "suzanne.cmesh").is_file()
    assert result.stdout.startswith(read_artifact(tmp_path / "suzanne.cmesh").id)


def test_prepare_refuses_a_flat_mesh_with_one_line(tmp_path: Path) -> None:
    result = run("mesh", "prepare", str(mesh_path("alligator.obj")), "-o", str(tmp_path / "a"))
    assert result.exit_code == 1
    assert result.stderr.startswith("cleave: error: the mesh encloses no volume")
    assert result.stderr.count("\n") == 1
    assert not (tmp_path / "a").exists()


def test_prepare_rejects_an_out_of_range_vertex_budget() -> None:
    result = run("mesh", "prepare", str(mesh_path("cow.obj")), "--max-vertices", "300")
    assert result.exit_code == 2
