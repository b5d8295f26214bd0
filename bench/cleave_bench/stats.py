"""Interleaved timing, spread and the run's provenance (commit, machine, libraries)."""

from __future__ import annotations

import datetime
import os
import platform
import statistics
import subprocess
import time
from collections.abc import Callable, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

from cleave.engine import freeze_heap

LIBRARIES = ("cleave", "numpy", "numba", "scipy", "manifold3d", "trimesh", "fastapi", "uvicorn")


def spread(samples_ms: Sequence[float]) -> dict[str, Any]:
    """Median, quartiles, extremes and the samples themselves (ms, rounded to 0.01)."""
    s = sorted(samples_ms)
    q = statistics.quantiles(s, n=4, method="inclusive") if len(s) > 1 else [s[0]] * 3
    return {
        "median_ms": round(statistics.median(s), 2),
        "p25_ms": round(q[0], 2),
        "p75_ms": round(q[2], 2),
        "min_ms": round(s[0], 2),
        "max_ms": round(s[-1], 2),
        "samples_ms": [round(x, 2) for x in samples_ms],
    }


def interleave(
    sides: dict[str, Callable[[int], object]], rounds: int, warmup: int = 1
) -> dict[str, list[float]]:
    """Run every side once per round, in an order that rotates from round to round
    (so load and cache effects fall on all alike); round ``r`` passes ``r`` to each side
    (its seed or impact). ``warmup`` untimed rounds first, then the heap is frozen as the
    service freezes it after its start-up warm-up. Wall milliseconds per side."""
    names = list(sides)
    for w in range(warmup):
        for name in names:
            sides[name](-1 - w)
    freeze_heap()
    out: dict[str, list[float]] = {n: [] for n in names}
    for r in range(rounds):
        k = r % len(names)
        for name in names[k:] + names[:k]:
            t = time.perf_counter()
            sides[name](r)
            out[name].append(1e3 * (time.perf_counter() - t))
    return out


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _commit() -> str:
    try:
        here = Path(__file__).resolve().parent
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, check=True
        )
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=here,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        return out.stdout.strip() + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def provenance() -> dict[str, Any]:
    """When, where and with what this run measured."""
    versions = {}
    for lib in LIBRARIES:
        try:
            versions[lib] = metadata.version(lib)
        except metadata.PackageNotFoundError:
            continue
    return {
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "commit": _commit(),
        "cpu": _cpu_model(),
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "libraries": versions,
    }
