"""A real uvicorn server on 127.0.0.1 (an ephemeral port), started by the tests."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import uvicorn

from cleave.api.app import create_app
from cleave.api.config import Settings


@dataclass
class LiveServer:
    """A running server: its base URL and app (same process, so tests can patch it)."""

    url: str
    app: Any
    server: uvicorn.Server
    thread: threading.Thread

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=15)


def start_server(store: Path, **overrides: Any) -> LiveServer:
    """Start uvicorn in a thread on 127.0.0.1:<free port>; wait (bounded) until it serves."""
    settings = Settings(store=str(store), host="127.0.0.1", port=0, **overrides)
    app = create_app(settings)
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    config = uvicorn.Config(app, log_level="warning", lifespan="on", access_log=False)
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 180
    while not server.started:
        if not thread.is_alive():
            raise RuntimeError("the test server exited during start-up")
        if time.monotonic() > deadline:
            server.should_exit = True
            raise RuntimeError("the test server did not start within 180 s")
        time.sleep(0.05)
    return LiveServer(f"http://127.0.0.1:{port}", app, server, thread)


@pytest.fixture(scope="session")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """The session's server: seeded (built-ins, sample mesh) and warm, no API key."""
    server = start_server(tmp_path_factory.mktemp("live") / "store")
    yield server
    server.stop()


@pytest.fixture(scope="session")
def locked(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """A second server that requires an API key for writes."""
    server = start_server(
        tmp_path_factory.mktemp("locked") / "store", api_key="k3y", seed=False, warm=False
    )
    yield server
    server.stop()
