"""The Python client is a distribution of its own: httpx is its only dependency, the
service's distribution does not ship it, and the service does not import it."""

from __future__ import annotations

import ast
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("numba", "numpy", "scipy", "trimesh", "manifold3d", "cleave", "cleave_patterns")


def test_the_client_depends_on_httpx_only() -> None:
    meta = tomllib.loads((ROOT / "clients/python/pyproject.toml").read_text(encoding="utf-8"))
    assert meta["project"]["name"] == "cleave-client"
    names = [
        dep.split(">")[0].split("<")[0].split("=")[0].strip()
        for dep in meta["project"]["dependencies"]
    ]
    assert names == ["httpx"]
    assert (ROOT / "clients/python/cleave_client/py.typed").exists()


def test_the_service_distribution_does_not_ship_the_client() -> None:
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert "clients/python" not in meta["tool"]["setuptools"]["packages"]["find"]["where"]


def test_importing_the_client_loads_none_of_the_service() -> None:
    code = "import sys, cleave_client, cleave_client.types\n"
    code += f"print([m for m in {HEAVY!r} if m in sys.modules])"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"


def test_the_service_does_not_import_the_client() -> None:
    offenders = []
    for path in sorted((ROOT / "service").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            if any(n == "cleave_client" or n.startswith("cleave_client.") for n in names):
                offenders.append(str(path.relative_to(ROOT)))
    assert offenders == []
