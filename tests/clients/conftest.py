"""A real uvicorn server on 127.0.0.1 (an ephemeral port), started by the tests."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from cleave.api.config import Settings
from tests.live_server import LiveServer, start_server

__all__ = ["LiveServer"]


@pytest.fixture(scope="session")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """The session's server: seeded (built-ins, sample mesh) and warm, no API key."""
    server = start_server(Settings(store=str(tmp_path_factory.mktemp("live") / "store")))
    yield server
    server.stop()


@pytest.fixture(scope="session")
def locked(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """A second server that requires an API key for writes."""
    store = tmp_path_factory.mktemp("locked") / "store"
    server = start_server(Settings(store=str(store), api_key="k3y", seed=False, warm=False))
    yield server
    server.stop()
