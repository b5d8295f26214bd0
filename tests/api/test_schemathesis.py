"""Schemathesis against the app: no 5xx, and no response that contradicts the spec.

The example count per operation is bounded so the default suite stays fast (40 per
operation, ~900 cases); ``CLEAVE_SCHEMATHESIS_EXAMPLES`` raises it (``make
schemathesis-large``: 120 per operation, in ``make test-all``). The app runs with small
limits so generated patterns are cheap.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import schemathesis
from hypothesis import HealthCheck, settings

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

from cleave.api.app import create_app
from cleave.api.config import Settings

MAX_EXAMPLES = int(os.environ.get("CLEAVE_SCHEMATHESIS_EXAMPLES", "40"))
API_KEY = "schemathesis-key"
_CASES = [0]  # cases run in this process
#: Every check runs except ``positive_data_acceptance``: some domain rules cannot be
#: written in JSON Schema (a zero impact direction, pattern points outside the region, grid
#: dims whose product is not the cell count); the app refuses those with a documented 422.
EXCLUDED = [schemathesis.checks.positive_data_acceptance]


BINARY_BODIES = [
    "application/vnd.cleave.pattern",
    "model/obj",
    "model/stl",
    "application/sla",
    "model/ply",
    "application/ply",
    "model/gltf-binary",
    "model/gltf+json",
]
schemathesis.serializer.alias(BINARY_BODIES, "application/octet-stream")

_STORE = Path(tempfile.mkdtemp(prefix="cleave-schemathesis-"))
APP = create_app(
    Settings(
        store=str(_STORE / "store"),
        warm=False,
        api_key=API_KEY,
        max_pattern_cells=64,
        max_body_bytes=1 << 20,
    )
)
schema = schemathesis.openapi.from_asgi("/openapi.json", APP)


@pytest.fixture(scope="module", autouse=True)
def _started() -> Iterator[None]:
    """Run the app's lifespan (store, seeding) around the module's tests."""
    with TestClient(APP):
        yield
    shutil.rmtree(_STORE, ignore_errors=True)
    if MAX_EXAMPLES >= 120 and _CASES[0]:  # the large run (one process): its total
        print(f"\nschemathesis: {_CASES[0]} cases, no server error")
        assert _CASES[0] >= 1000, f"only {_CASES[0]} schemathesis cases ran"


@pytest.mark.slow  # every operation, up to 8 s each
@schema.parametrize()
@settings(
    max_examples=MAX_EXAMPLES,
    deadline=None,
    suppress_health_check=list(HealthCheck),
    derandomize=True,
)
def test_api_conforms(case: Any) -> None:
    _CASES[0] += 1
    case.call_and_validate(headers={"X-API-Key": API_KEY}, excluded_checks=EXCLUDED)
