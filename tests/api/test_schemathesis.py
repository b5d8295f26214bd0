"""Schemathesis against the app: no 5xx, and no response that contradicts the spec.

The example count per operation is bounded so the suite stays fast (see the budget in
the README); the app runs with small limits so generated patterns are cheap.
"""

from __future__ import annotations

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

MAX_EXAMPLES = 40
API_KEY = "schemathesis-key"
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


@pytest.mark.slow  # every operation, up to 8 s each
@schema.parametrize()
@settings(
    max_examples=MAX_EXAMPLES,
    deadline=None,
    suppress_health_check=list(HealthCheck),
    derandomize=True,
)
def test_api_conforms(case: Any) -> None:
    case.call_and_validate(headers={"X-API-Key": API_KEY}, excluded_checks=EXCLUDED)
