"""The service's warm-up reaches every kernel a request may need, so that no request
compiles one (on a fresh install a first compile takes seconds: the bunny's first full
fracture spent ~7 s compiling the cut's join kernels, its first local one ~2 s) or loads
one from numba's cache (tens of milliseconds)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from tests.conftest import REPO

#: Kernels the sample rock's fracture does not reach: the triangle cut in parts (its
#: estimate and join), the remainder's slots, the hull corners inside the mesh, a hull
#: reduced to the budget from Python, the clip behind the plane that parts two islands.
RARE = {
    "cleave.engine.cut._cut_kernel": [
        "sampled_work",
        "mark_edge_ends",
        "join_keys",
        "renumber",
    ],
    "cleave.engine.collision._collision_kernel": [
        "slot_vertices",
        "in_planes_pairs",
        "reduce_to_budget",
    ],
    "cleave_geometry._clip_kernel": ["triangulate", "volume"],
}

_PROBE = """
import importlib, json, sys
from cleave.api import backend, sample
from cleave.prep import prepare_mesh
import cleave_patterns
rock = prepare_mesh(sample.sample_obj(), sample.SAMPLE_FILENAME)
backend.warm(rock, cleave_patterns.build("uniform-64"))
rare = json.loads(sys.argv[1])
print(json.dumps({m: {f: len(getattr(importlib.import_module(m), f).signatures) for f in fs}
                  for m, fs in rare.items()}))
"""


def test_the_service_warm_up_reaches_the_rare_kernels() -> None:
    """In a fresh process, the service's warm-up (``backend.warm``: the sample rock, a
    finer rock cut in parts, the rest) gives each rare kernel a compiled signature."""
    env = {**os.environ, "CLEAVE_ENGINE_THREADS": "2"}
    out = subprocess.run(
        [sys.executable, "-c", _PROBE, json.dumps(RARE)],
        capture_output=True,
        text=True,
        env=env,
        cwd=REPO,
        timeout=600,
        check=True,
    )
    counts = json.loads(out.stdout.strip().splitlines()[-1])
    missing = [f"{m}.{f}" for m, fs in counts.items() for f, n in fs.items() if n == 0]
    assert not missing, f"not reached by the warm-up: {missing}"
