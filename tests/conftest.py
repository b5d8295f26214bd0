"""Shared test fixtures: where the real test meshes are, and what is missing without them.

The real meshes (the classic test models of geometry processing; a README beside them) are
read from ``$CLEAVE_MESHES``, else from ``../shared/meshes`` beside the checkout: the
same setting the C++ and TypeScript client suites use. Tests that need one call
:func:`mesh_path` and skip without it; the run then ends with one line saying how many
tests skipped for that reason. The tests on procedural shapes run either way.
"""

from __future__ import annotations

import gc
import os
from collections.abc import Generator, Iterator
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _meshes_dir() -> Path:
    env = os.environ.get("CLEAVE_MESHES")
    return Path(env).expanduser() if env else REPO.parent / "shared" / "meshes"


#: The folder of the real test meshes (``$CLEAVE_MESHES``, else ``../shared/meshes``).
MESHES = _meshes_dir()

#: The start of every skip reason for a missing real mesh (counted at the end of the run).
NO_MESH = "real test mesh absent"


def mesh_path(name: str) -> Path:
    """Path of a real test mesh (or its texture), skipping the test when it is absent."""
    path = MESHES / name
    if not MESHES.is_dir():  # one reason for every test, so ``-ra`` lists it once
        pytest.skip(f"{NO_MESH}: {MESHES} is not a folder (set CLEAVE_MESHES)")
    if not path.is_file():
        pytest.skip(f"{NO_MESH}: {name} is not in {MESHES} (set CLEAVE_MESHES)")
    return path


def _skipped_for_lack_of_meshes(reports: list[pytest.TestReport]) -> int:
    count = 0
    for rep in reports:
        longrepr = rep.longrepr
        reason = longrepr[2] if isinstance(longrepr, tuple) else str(longrepr)
        count += NO_MESH in reason
    return count


@pytest.hookimpl(wrapper=True, tryfirst=True)
def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> Generator[None]:
    """One line at the end of the run (after the short summary, which this hook wraps):
    how many tests skipped for lack of real meshes."""
    yield
    count = _skipped_for_lack_of_meshes(terminalreporter.stats.get("skipped", []))
    if count:
        terminalreporter.write_sep(
            "=",
            f"{count} test{'s' * (count != 1)} skipped for lack of the real test meshes in "
            f"{MESHES} (set CLEAVE_MESHES to a copy of alecjacobson/common-3d-test-models' data/)",
            yellow=True,
            bold=True,
        )


@pytest.fixture
def unfrozen() -> Iterator[None]:
    """No object in the collector's permanent generation, before and after the test
    (what :func:`cleave.engine.freeze_heap` and a started service leave frozen)."""
    gc.unfreeze()
    yield
    gc.unfreeze()


# CI runs property tests on a fixed, reproducible set of examples; local runs explore.
from hypothesis import settings as _hypothesis_settings  # noqa: E402

_hypothesis_settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    _hypothesis_settings.load_profile("ci")
