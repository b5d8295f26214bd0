"""``cleave-bench patterns``: Cleave's Voronoi cells against voro++ on the same sites, in
the same run, interleaved.

Every round draws fresh uniform sites in the cube [-1, 1]³ (a seed per round) and runs
each side on them, the order rotating from round to round, after an untimed warm-up
round. Sides (see :data:`COMPUTES` for what each one computes):

* ``cleave`` / ``cleave_1_thread`` — :func:`cleave_geometry.voronoi_cells` in the cube,
  on the machine's cores (the default) and on one thread;
* ``voropp_library`` — voro++'s library, timed inside a small C++ program
  (``bench/peers/voropp_bench.cc``, built by ``make bench-peers``) from the container's
  set-up to the last cell, the site file read before the clock starts: the fair
  baseline;
* ``voropp_cli`` — Debian's ``voro++`` command on the same site file, wall time of the
  process: file parsing and the text output included;
* ``scipy`` — ``scipy.spatial.Delaunay`` for the neighbours, then one
  ``HalfspaceIntersection`` per cell (what a hand-rolled Python generator would do).

voro++ 0.4.6 (Debian's) computes on one thread. The voro++ sides are left out, and
``peers`` says why, when it is not installed.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import Delaunay, HalfspaceIntersection

from cleave_bench.stats import interleave, provenance, spread
from cleave_geometry import cube, voronoi_cells

REPO = Path(__file__).resolve().parents[2]
#: Where ``make bench-peers`` builds the voro++ library timer.
VOROPP_BENCH = REPO / ".tools" / "bin" / "voropp-bench"
#: The cells' statistics the voro++ command writes: what Cleave's cells hold.
VOROPP_CLI_FORMAT = "%i %P %t %n %l %f %v %C"

COMPUTES = {
    "cleave": "every cell's vertices, faces (vertex lists), neighbours, face planes, face "
    "areas, volume and centroid, as flat arrays (cleave_geometry.voronoi_cells)",
    "voropp_library": "every cell's vertices, face vertex lists, neighbours, face normals, "
    "face areas, volume and centroid, appended to flat arrays (voronoicell_neighbor; "
    "container set up as voro++'s command line does); the site file is read untimed",
    "voropp_cli": f"the voro++ command with -c '{VOROPP_CLI_FORMAT}' (the same statistics "
    "as text): process start, parsing the site file and writing the output included",
    "scipy": "scipy Delaunay for the neighbours, then a HalfspaceIntersection per cell: "
    "each cell's vertices only",
}

_CUBE_HALFSPACES = np.array(
    [[1, 0, 0, -1], [-1, 0, 0, -1], [0, 1, 0, -1], [0, -1, 0, -1], [0, 0, 1, -1], [0, 0, -1, -1]],
    dtype=np.float64,
)


def baseline_cells(sites: NDArray[np.float64]) -> int:
    """Delaunay + per-cell HalfspaceIntersection; returns the vertex count (as a check)."""
    tri = Delaunay(sites)
    indptr, neighbours = tri.vertex_neighbor_vertices
    total = 0
    for i in range(len(sites)):
        nb = neighbours[indptr[i] : indptr[i + 1]]
        normals = sites[nb] - sites[i]
        offsets = np.einsum("ij,ij->i", normals, 0.5 * (sites[nb] + sites[i]))
        hs = np.vstack([np.column_stack([normals, -offsets]), _CUBE_HALFSPACES])
        total += len(HalfspaceIntersection(hs, sites[i]).intersections)
    return total


def round_sites(cells: int, round_index: int, seed: int) -> NDArray[np.float64]:
    """The sites of round ``round_index`` (-1: the warm-up): uniform, strictly inside."""
    rng = np.random.default_rng((seed, cells, round_index + 1))
    return rng.uniform(-0.999, 0.999, (cells, 3))


def _write_sites(path: Path, sites: NDArray[np.float64]) -> None:
    """``id x y z`` lines with every double exact (17 significant digits)."""
    rows = np.column_stack([np.arange(len(sites)), sites])
    np.savetxt(path, rows, fmt=["%d", "%.17g", "%.17g", "%.17g"])


def _voropp_version() -> str | None:
    try:
        out = subprocess.run(
            ["dpkg-query", "-W", "-f", "${Version}", "voro++"],
            capture_output=True,
            text=True,
            check=True,
        )
    except (OSError, subprocess.CalledProcessError):
        return None
    return out.stdout.strip() or None


def peers() -> dict[str, Any]:
    """Which voro++ sides this machine can run, and why not."""
    cli = shutil.which("voro++")
    lib = VOROPP_BENCH if VOROPP_BENCH.is_file() else None
    note = []
    if cli is None:
        note.append("the voro++ command is not installed (make bench-peers, as root)")
    if lib is None:
        note.append(f"{VOROPP_BENCH.relative_to(REPO)} is not built (make bench-peers)")
    return {
        "voropp": {
            "package_version": _voropp_version(),
            "cli": cli,
            "library_bench": str(lib.relative_to(REPO)) if lib else None,
            "threads": 1,
            "note": "; ".join(note) or "both voro++ sides measured",
        }
    }


class _Case:
    """One cell count: the sites (and their files) of every round, and the sides."""

    def __init__(self, cells: int, rounds: int, seed: int, folder: Path) -> None:
        self.cells = cells
        self.sites = [round_sites(cells, r, seed) for r in range(-1, rounds)]
        self.files: list[Path] = []
        for r, s in enumerate(self.sites):
            path = folder / f"sites-{cells}-{r}.txt"
            _write_sites(path, s)
            self.files.append(path)
        self.region = cube()
        self.reported: list[dict[str, Any]] = []
        self.volumes: list[float] = []

    def cleave(self, threads: int | None) -> Callable[[int], object]:
        def side(r: int) -> None:
            cells = voronoi_cells(self.sites[r + 1], self.region, threads=threads)
            if r >= 0 and threads is None:
                self.volumes.append(float(cells.volumes.sum()))

        return side

    def voropp_library(self, program: Path) -> Callable[[int], object]:
        def side(r: int) -> None:
            out = subprocess.run(
                [str(program), str(self.files[r + 1])], capture_output=True, text=True, check=True
            )
            if r >= 0:
                self.reported.append(json.loads(out.stdout))

        return side

    def voropp_cli(self, command: str) -> Callable[[int], object]:
        def side(r: int) -> None:
            path = self.files[r + 1]
            subprocess.run(
                [command, "-c", VOROPP_CLI_FORMAT, "-1", "1", "-1", "1", "-1", "1", str(path)],
                capture_output=True,
                check=True,
            )

        return side

    def scipy(self) -> Callable[[int], object]:
        return lambda r: baseline_cells(self.sites[r + 1])


def run_case(cells: int, rounds: int, seed: int, with_scipy: bool = True) -> dict[str, Any]:
    """Every available side on ``cells`` sites, ``rounds`` interleaved rounds."""
    available = peers()["voropp"]
    with tempfile.TemporaryDirectory(prefix="cleave-bench-patterns-") as tmp:
        case = _Case(cells, rounds, seed, Path(tmp))
        sides: dict[str, Callable[[int], object]] = {
            "cleave": case.cleave(None),
            "cleave_1_thread": case.cleave(1),
        }
        if available["library_bench"]:
            sides["voropp_library"] = case.voropp_library(VOROPP_BENCH)
        if available["cli"]:
            sides["voropp_cli"] = case.voropp_cli(available["cli"])
        if with_scipy:
            sides["scipy"] = case.scipy()
        timed = interleave(sides, rounds)
    if case.reported:  # voro++'s own clock, not the process around it
        timed["voropp_library"] = [float(x["compute_ms"]) for x in case.reported]
    return _summary(case, timed)


def _summary(case: _Case, timed: dict[str, list[float]]) -> dict[str, Any]:
    """Spread, cells/s and ratios (a baseline's median over Cleave's: > 1 is faster)."""
    out_sides = {k: spread(v) for k, v in timed.items()}
    med = {k: v["median_ms"] for k, v in out_sides.items()}
    ratios = {}
    for base in ("voropp_library", "voropp_cli", "scipy"):
        if base in med:
            ratios[f"vs_{base}"] = round(med[base] / med["cleave"], 2)
            ratios[f"1_thread_vs_{base}"] = round(med[base] / med["cleave_1_thread"], 2)
    checks: dict[str, Any] = {"cleave_volume": round(float(np.median(case.volumes)), 9)}
    if case.reported:
        checks["voropp_volume"] = round(
            float(np.median([x["total_volume"] for x in case.reported])), 9
        )
        checks["voropp_cells"] = min(int(x["cells"]) for x in case.reported)
        checks["voropp_blocks"] = case.reported[0]["blocks"]
    return {
        "cells": case.cells,
        "rounds": len(case.sites) - 1,
        "sides": out_sides,
        "cells_per_s": {k: round(case.cells / (v / 1e3)) for k, v in med.items()},
        "ratios": ratios,
        "checks": checks,
    }


def run(sizes: Sequence[int] = (200, 1000, 5000), rounds: int = 7, seed: int = 1) -> dict[str, Any]:
    """Every side at every cell count; returns the JSON report."""
    from cleave_geometry.voronoi import ALGORITHM_VERSION

    start = time.perf_counter()
    voronoi_cells(round_sites(64, -1, seed), cube())  # load (or compile) the kernel
    cases = [run_case(n, rounds, seed) for n in sizes]
    return {
        "benchmark": "patterns",
        "provenance": provenance(),
        "peers": peers(),
        "region": "cube [-1, 1]^3",
        "sites": "uniform in [-0.999, 0.999]^3, fresh per round: numpy default_rng((seed, "
        "cells, round + 1)); every side gets the same sites (exact doubles in the file)",
        "seed": seed,
        "cleave_threads": "the machine's cores (voronoi_cells' default) and 1",
        "algorithm_version": ALGORITHM_VERSION,
        "computes": COMPUTES,
        "goal": {"ratio_vs_voropp_library": 1.0, "cells": [1000, 5000]},
        "seconds": round(time.perf_counter() - start, 1),
        "cases": cases,
    }
