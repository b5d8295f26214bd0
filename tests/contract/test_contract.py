"""Every client runs the same scenario (SCENARIO.md) against one real server; they agree.

The Python, TypeScript and C++ programs each print one JSON document; the test compares
them: the same mesh, pattern, result, fragment and variant IDs and the same byte sizes.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from cleave.api.config import Settings
from tests.conftest import mesh_path
from tests.live_server import LiveServer, start_server

ROOT = Path(__file__).resolve().parents[2]
API_KEY = "contract-key"
TS_PROGRAM = ROOT / "clients/typescript/dist/examples/contract.js"
CPP_PROGRAM = ROOT / "clients/cpp/build/cleave_contract"


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    live = start_server(
        Settings(store=str(tmp_path_factory.mktemp("store")), api_key=API_KEY, workers=2)
    )
    yield live
    live.stop()


def _run(command: list[str], server: LiveServer) -> dict[str, Any]:
    args = [*command, server.url, API_KEY, str(mesh_path("spot.obj"))]
    done = subprocess.run(args, capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert done.returncode == 0, f"{command[-1]} failed:\n{done.stderr}\n{done.stdout}"
    doc: dict[str, Any] = json.loads(done.stdout)
    return doc


def _require(program: Path, how: str) -> Path:
    if not program.exists():
        pytest.fail(f"{program.relative_to(ROOT)} is missing: {how}")
    return program


@pytest.fixture(scope="module")
def python_doc(server: LiveServer) -> dict[str, Any]:
    return _run([sys.executable, "-m", "tests.contract.scenario_python"], server)


def test_python_scenario_is_complete(python_doc: dict[str, Any]) -> None:
    frac = python_doc["fracture"]
    assert frac["head_cells"] == python_doc["pattern"]["cells"] == 24
    assert frac["tail_fragments"] == len(frac["fragments"]) > 1
    assert [r["id"] for r in python_doc["fragment_reads"]] == [f["id"] for f in frac["fragments"]]
    assert [r["glb_bytes"] for r in python_doc["fragment_reads"]] == [
        f["glb_bytes"] for f in frac["fragments"]
    ]
    assert python_doc["result_glb_bytes"] > sum(f["glb_bytes"] for f in frac["fragments"]) // 2
    assert python_doc["swap"]["variant_bytes"] > 0
    cases = {e["case"]: (e["status"], e["type"]) for e in python_doc["errors"]}
    assert cases == {
        "unknown_mesh": (404, "urn:cleave:problem:not-found"),
        "bad_pattern": (422, cases["bad_pattern"][1]),
        "no_api_key": (401, cases["no_api_key"][1]),
        "unknown_pattern": (404, "urn:cleave:problem:not-found"),
        "bad_stream_ref": (422, "urn:cleave:problem:validation-error"),
    }
    assert all(t.startswith("urn:cleave:problem:") for _, t in cases.values())


def test_typescript_client_agrees(server: LiveServer, python_doc: dict[str, Any]) -> None:
    program = _require(TS_PROGRAM, "run `make test-setup` (builds clients/typescript)")
    assert _run(["node", str(program)], server) == python_doc


def test_cpp_client_agrees(server: LiveServer, python_doc: dict[str, Any]) -> None:
    program = _require(CPP_PROGRAM, "run `make test-setup` (builds clients/cpp)")
    assert _run([str(program)], server) == python_doc


def test_scenario_is_repeatable(server: LiveServer, python_doc: dict[str, Any]) -> None:
    """A second Python run (results now cached) prints the same document."""
    env_doc = _run([sys.executable, "-m", "tests.contract.scenario_python"], server)
    assert env_doc == python_doc
