"""``cleave pattern …`` as a user runs it: IDs, info, export, preview, library, errors."""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner, Result
from PIL import Image

from cleave.cli import cli
from cleave_patterns import BUILTINS, load


def run(*args: str) -> Result:
    return CliRunner().invoke(cli, list(args))


def test_new_prints_the_id_and_the_same_command_gives_the_same_id(tmp_path: Path) -> None:
    args = [
        "pattern",
        "new",
        "--kind",
        "clustered",
        "--cells",
        "150",
        "--seed",
        "4",
        "--bias",
        "1.5",
    ]
    first = run(*args, "-o", str(tmp_path / "a.cpat"))
    second = run(*args, "-o", str(tmp_path / "b.cpat"))
    assert first.exit_code == 0, first.stderr
    pid = first.stdout.strip()
    assert pid.startswith("pat_") and pid == second.stdout.strip()
    assert (tmp_path / "a.cpat").read_bytes() == (tmp_path / "b.cpat").read_bytes()
    assert load(tmp_path / "a.cpat").id == pid


def test_info_reports_identity_spec_and_volume(tmp_path: Path) -> None:
    out = tmp_path / "g.cpat"
    assert (
        run(
            "pattern", "new", "--kind", "radial", "--cells", "40", "--sectors", "8", "-o", str(out)
        ).exit_code
        == 0
    )
    info = json.loads(run("pattern", "info", str(out), "--json").stdout)
    assert info["kind"] == "radial" and info["cells"] == 40 and info["seed"] == 0
    assert info["region"] == {"kind": "cube", "half_size": 1.0}
    assert info["volume_total"] == pytest.approx(8.0, rel=1e-12)
    assert info["params"]["sectors"] == 8 and info["params"]["ring_scale"] == 1.4
    assert info["id"] == load(out).id and info["bytes"] == out.stat().st_size
    text = run("pattern", "info", str(out)).stdout
    assert "kind          radial" in text and info["id"] in text


def test_export_cells_partition_the_region_when_checked_independently(tmp_path: Path) -> None:
    out = tmp_path / "u.cpat"
    run("pattern", "new", "--kind", "uniform", "--cells", "60", "--seed", "2", "-o", str(out))
    assert run("pattern", "export", str(out), "-o", str(tmp_path / "c.json")).exit_code == 0
    cells = json.loads((tmp_path / "c.json").read_text())["cells"]
    assert len(cells) == 60
    # Rebuild every cell's half-spaces from its vertices and faces alone.
    rng = np.random.default_rng(0)
    pts = rng.uniform(-1, 1, (3000, 3))
    hits = np.zeros(len(pts), dtype=int)
    total = 0.0
    for cell in cells:
        v = np.array(cell["vertices"])
        inside = np.ones(len(pts), dtype=bool)
        assert len(cell["neighbors"]) == len(cell["faces"])
        for face in cell["faces"]:
            p = v[face]
            n = np.cross(p[1] - p[0], p[2] - p[0])
            n /= np.linalg.norm(n)
            inside &= (pts - p[0]) @ n <= 1e-12
            total += float(np.dot(p[0], 0.5 * np.cross(p, np.roll(p, -1, axis=0)).sum(axis=0))) / 3
        hits += inside
        assert all(
            np.dot(cell["site"] - v[f[0]], np.cross(v[f[1]] - v[f[0]], v[f[2]] - v[f[0]])) < 0
            for f in cell["faces"]
        )
    assert np.all(hits == 1)
    assert total == pytest.approx(8.0, rel=1e-9)


@pytest.mark.parametrize(
    ("kind", "extra"),
    [
        ("uniform", []),
        ("clustered", []),
        ("radial", []),
        ("lloyd", ["--iterations", "2"]),
        ("anisotropic", []),
        ("grid", ["--stagger"]),
    ],
)
def test_preview_draws_the_cells_for_every_kind(
    tmp_path: Path, kind: str, extra: list[str]
) -> None:
    out = tmp_path / "p.cpat"
    assert (
        run("pattern", "new", "--kind", kind, "--cells", "48", *extra, "-o", str(out)).exit_code
        == 0
    )
    res = run("pattern", "preview", str(out), "-o", str(tmp_path / "p.png"), "--size", "300")
    assert res.exit_code == 0, res.stderr
    img = Image.open(io.BytesIO((tmp_path / "p.png").read_bytes())).convert("RGB")
    assert img.size[1] > 300
    colours = {c for _, c in img.getcolors(maxcolors=1 << 20) or []}
    assert len(colours) > 200  # many shaded cell colours, not a blank canvas


def test_points_from_a_text_file(tmp_path: Path) -> None:
    pts = tmp_path / "sites.txt"
    pts.write_text("# x y z\n0.1 0.2 0.3\n-0.5, 0.5, 0\n0.7 -0.7 0.7\n")
    res = run(
        "pattern",
        "new",
        "--kind",
        "points",
        "--points",
        str(pts),
        "-o",
        str(tmp_path / "p.cpat"),
        "--json",
    )
    assert res.exit_code == 0, res.stderr
    assert json.loads(res.stdout)["cells"] == 3


def test_library_lists_every_builtin_with_its_id(tmp_path: Path) -> None:
    res = run("pattern", "library", "--json", "--write", str(tmp_path))
    rows = json.loads(res.stdout)["patterns"]
    assert [r["name"] for r in rows] == [b.name for b in BUILTINS]
    for row in rows:
        assert load(tmp_path / f"{row['name']}.cpat").id == row["id"]
    assert "uniform-200" in run("pattern", "library").stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--kind", "uniform", "--cells", "0"], "cells must be between 1 and 100000, got 0"),
        (["--kind", "marble", "--cells", "5"], "unknown pattern kind 'marble'"),
        (["--kind", "radial", "--cells", "5", "--jitter", "nan"], "'jitter' must be finite"),
        (["--kind", "uniform", "--cells", "5", "--sectors", "4"], "--sectors does not apply"),
        (["--kind", "uniform", "--cells", "five"], "cells must be an integer"),
        (["--kind", "uniform"], "cells is required"),
        (["--kind", "points", "--points", "/nonexistent"], "cannot read points"),
        (["--kind", "grid", "--cells", "5", "--region", "sphere"], "needs the cube region"),
    ],
)
def test_bad_options_give_one_line_errors(tmp_path: Path, args: list[str], message: str) -> None:
    res = run("pattern", "new", *args, "-o", str(tmp_path / "x.cpat"))
    assert res.exit_code == 1
    assert res.stderr.count("\n") == 1 and message in res.stderr
    assert res.stderr.startswith("cleave: error: ")
    assert not (tmp_path / "x.cpat").exists()


def test_unreadable_and_damaged_files_give_one_line_errors(tmp_path: Path) -> None:
    bad = tmp_path / "bad.cpat"
    bad.write_bytes(b"\0" * 200)
    for args in (
        ["info", str(bad)],
        ["info", str(tmp_path / "none.cpat")],
        ["export", str(bad), "-o", "-"],
        ["preview", str(bad), "-o", str(tmp_path / "x.png")],
    ):
        res = run("pattern", *args)
        assert res.exit_code == 1 and res.stderr.count("\n") == 1, res.stderr


def test_usage_errors_exit_2_on_one_line() -> None:
    res = run("pattern", "frobnicate")
    assert res.exit_code == 2 and res.stderr.count("\n") == 1
    assert "No such command 'frobnicate'" in res.stderr


def test_the_installed_console_script_reports_errors_without_a_traceback(tmp_path: Path) -> None:
    exe = Path(sys.executable).parent / "cleave"
    proc = subprocess.run(
        [str(exe), "pattern", "info", str(tmp_path / "missing.cpat")],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 1
    assert proc.stderr.strip().startswith("cleave: error:") and "Traceback" not in proc.stderr
    assert proc.stderr.count("\n") == 1
