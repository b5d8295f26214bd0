"""``cleave serve`` in a child process for the service benchmarks."""

from __future__ import annotations

import contextlib
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import click
import httpx


@dataclass(frozen=True)
class Server:
    """A running server: its base URL, port and process ID."""

    url: str
    port: int
    pid: int


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM, socket.IPPROTO_TCP) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@contextlib.contextmanager
def served(store: Path, timeout: float = 300.0) -> Iterator[Server]:
    """``cleave serve`` on a free port with ``store``; yields it once ``/readyz`` answers
    200, stops it afterwards (:class:`click.ClickException` if it exits or never gets
    ready)."""
    port = free_port()
    cmd = [sys.executable, "-m", "cleave.cli", "serve", "--host", "127.0.0.1", "--port",
           str(port), "--store", str(store), "--log-level", "warning"]  # fmt: skip
    # stderr to a file, not a pipe: nobody reads a pipe while the bench runs, and a full
    # one would stall the server
    with tempfile.TemporaryFile() as log:
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=log)
        server = Server(f"http://127.0.0.1:{port}", port, proc.pid)
        try:
            _wait_ready(server.url, proc, log, timeout)
            yield server
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=5)


def _wait_ready(url: str, proc: subprocess.Popen[bytes], log: IO[bytes], timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while True:
        if proc.poll() is not None:
            log.seek(0)
            err = log.read().decode(errors="replace")
            raise click.ClickException(f"the server exited during start-up: {err[-500:]}")
        try:
            if httpx.get(f"{url}/readyz", timeout=2).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        if time.monotonic() > deadline:
            raise click.ClickException(f"the server did not become ready within {timeout:g} s")
        time.sleep(0.2)
