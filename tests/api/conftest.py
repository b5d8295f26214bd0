"""Fixtures for the HTTP layer: apps on temporary stores, and problem-body checks."""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

from cleave.api.app import create_app
from cleave.api.config import Settings

AppClient = Callable[..., TestClient]


@pytest.fixture
def make_client(tmp_path: Path) -> Iterator[AppClient]:
    """``make_client(**settings)``: a started app (lifespan run) on a fresh store."""
    opened: list[TestClient] = []

    def make(**overrides: Any) -> TestClient:
        fields: dict[str, Any] = {
            "store": str(tmp_path / f"store{len(opened)}"),
            "seed": False,
            "warm": False,
        }
        fields.update(overrides)
        client = TestClient(create_app(Settings(**fields)), raise_server_exceptions=False)
        client.__enter__()
        opened.append(client)
        return client

    yield make
    for client in opened:
        client.__exit__(None, None, None)


@pytest.fixture
def client(make_client: AppClient) -> TestClient:
    """An unseeded app on a fresh store, no API key."""
    return make_client()


@pytest.fixture(scope="session")
def seeded(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    """One app for the session: built-in patterns and the sample mesh seeded, warmed."""
    store = tmp_path_factory.mktemp("seeded") / "store"
    client = TestClient(create_app(Settings(store=str(store))), raise_server_exceptions=False)
    with client:
        yield client


def assert_problem(response: Any, status: int, slug: str, *fragments: str) -> dict[str, Any]:
    """The response is an RFC 9457 problem with ``status``, type slug and detail text."""
    assert response.status_code == status, response.text
    assert response.headers["content-type"].startswith("application/problem+json")
    body: dict[str, Any] = response.json()
    assert body["status"] == status
    assert body["type"] == f"urn:cleave:problem:{slug}", body
    assert isinstance(body["title"], str) and body["title"]
    assert isinstance(body["detail"], str) and body["detail"]
    for text in fragments:
        assert text in body["detail"], body["detail"]
    assert "Traceback" not in response.text
    return body
