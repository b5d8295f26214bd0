"""Print the project's dependencies, one requirement a line (run by docker/Dockerfile).

``python requirements.py pyproject.toml [EXTRA ...]`` reads ``[project] dependencies`` and
the named ``[project.optional-dependencies]`` from the file, so that the image's builder
can install every dependency (with the pins of constraints.txt) in a layer of its own,
before the sources are copied: a change to the sources then reinstalls only the project
(``pip install --no-deps``), not numpy, numba and the rest. Standard library only.
"""

from __future__ import annotations

import sys
import tomllib
from pathlib import Path


def requirements(pyproject: Path, extras: list[str]) -> list[str]:
    """The requirements of the project and of ``extras``, in file order, each once."""
    project = tomllib.loads(pyproject.read_text(encoding="utf-8"))["project"]
    optional = project.get("optional-dependencies", {})
    unknown = [e for e in extras if e not in optional]
    if unknown:
        raise SystemExit(f"requirements.py: {pyproject} has no extra {', '.join(unknown)}")
    found = list(project.get("dependencies", []))
    for extra in extras:
        found += optional[extra]
    return list(dict.fromkeys(found))


def main(argv: list[str]) -> int:
    if not argv:
        print("usage: python requirements.py PYPROJECT [EXTRA ...]", file=sys.stderr)
        return 2
    print("\n".join(requirements(Path(argv[0]), argv[1:])))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
