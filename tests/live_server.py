"""A real server in this process, for the tests: uvicorn in a thread on
127.0.0.1 and an ephemeral port, started and stopped with bounded waits."""

from __future__ import annotations

import socket
import threading
import time
from dataclasses import dataclass, replace
from typing import Any

import uvicorn

from cleave.api.app import create_app
from cleave.api.config import Settings
from cleave.api.protocol import ProblemH11Protocol


@dataclass
class LiveServer:
    """A running server: its base URL and its app (same process: tests may patch it)."""

    url: str
    app: Any
    server: uvicorn.Server
    thread: threading.Thread

    def stop(self) -> None:
        """Ask the server to exit and wait for it (at most 15 s)."""
        self.server.should_exit = True
        self.thread.join(timeout=15)


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free now (for servers started in another process)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def start_server(settings: Settings, start_timeout: float = 180.0) -> LiveServer:
    """Start the app on 127.0.0.1:<free port>; return once it serves (start-up seeds and
    warms, hence the generous bound)."""
    settings = replace(settings, host="127.0.0.1")
    app = create_app(settings)
    # IPPROTO_TCP explicitly: asyncio sets TCP_NODELAY on accepted connections only for
    # sockets whose protocol says TCP (proto 0 would leave Nagle on: ~40 ms per request).
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM, socket.IPPROTO_TCP)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    sock.bind(("127.0.0.1", 0))
    port = int(sock.getsockname()[1])
    config = uvicorn.Config(
        app, log_level="warning", lifespan="on", access_log=False, http=ProblemH11Protocol
    )
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + start_timeout
    while not server.started:
        if not thread.is_alive():
            sock.close()
            raise RuntimeError("the server exited during start-up")
        if time.monotonic() > deadline:
            server.should_exit = True
            raise RuntimeError(f"the server did not start within {start_timeout} s")
        time.sleep(0.05)
    return LiveServer(f"http://127.0.0.1:{port}", app, server, thread)
