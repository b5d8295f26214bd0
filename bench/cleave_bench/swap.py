"""``cleave-bench swap``: swap-lookup latency and throughput over loopback HTTP, against
``GET /healthz`` (the floor: the cheapest route of the same server) in the same run.

The server is a real ``cleave serve`` in its own process (127.0.0.1, a free port, a
temporary store, seeded with the sample mesh); a variant set of the sample is built
through the API. The load generator is a minimal asyncio HTTP/1.1 keep-alive client (so
the client costs little of the 2 cores the server also uses):

* latency: sequential requests on one connection — p50 and p99;
* throughput: ``connections`` concurrent keep-alive connections for ``seconds`` each —
  requests/s; the ratio swap / healthz is the figure of merit.
"""

from __future__ import annotations

import asyncio
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _request(method: str, path: str, body: bytes = b"") -> bytes:
    head = f"{method} {path} HTTP/1.1\r\nHost: 127.0.0.1\r\n"
    if body:
        head += f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n"
    return (head + "\r\n").encode() + body


async def _roundtrip(reader: asyncio.StreamReader, writer: asyncio.StreamWriter, raw: bytes) -> int:
    writer.write(raw)
    head = await reader.readuntil(b"\r\n\r\n")
    status = int(head[9:12])
    length = 0
    for line in head.split(b"\r\n"):
        if line[:15].lower() == b"content-length:":
            length = int(line[15:])
    if length:
        await reader.readexactly(length)
    return status


async def _latencies(port: int, raw: bytes, count: int) -> list[float]:
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    out = []
    try:
        for _ in range(count):
            t = time.perf_counter()
            status = await _roundtrip(reader, writer, raw)
            out.append(time.perf_counter() - t)
            if status != 200:
                raise RuntimeError(f"benchmark request failed with HTTP {status}")
    finally:
        writer.close()
    return out


async def _throughput(port: int, raw: bytes, connections: int, seconds: float) -> float:
    stop = time.perf_counter() + seconds
    done = [0]

    async def worker() -> None:
        reader, writer = await asyncio.open_connection("127.0.0.1", port)
        try:
            while time.perf_counter() < stop:
                if await _roundtrip(reader, writer, raw) != 200:
                    raise RuntimeError("benchmark request failed")
                done[0] += 1
        finally:
            writer.close()

    start = time.perf_counter()
    await asyncio.gather(*(worker() for _ in range(connections)))
    return done[0] / (time.perf_counter() - start)


def _ms(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return round(1e3 * ordered[min(len(ordered) - 1, int(q * len(ordered)))], 4)


def run(
    count: int = 16, requests: int = 2000, connections: int = 32, seconds: float = 5.0
) -> dict[str, Any]:
    """Start a server, build variants of the sample mesh, measure; the JSON report."""
    port = _free_port()
    with tempfile.TemporaryDirectory(prefix="cleave-bench-swap-") as tmp:
        env = {**os.environ, "CLEAVE_STORE": str(Path(tmp) / "store")}
        cmd = [sys.executable, "-m", "cleave.cli", "serve", "--port", str(port)]
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        try:
            base = f"http://127.0.0.1:{port}"
            with httpx.Client(base_url=base, timeout=300) as http:
                _wait_ready(http, proc)
                res = http.post(
                    "/v1/meshes/sample/variants", json={"pattern": "uniform-64", "count": count}
                )
                res.raise_for_status()
                job = _wait_job(http, res.headers["location"])
                mesh_id = job["result"]["mesh_id"]
                sites = http.get(f"/v1/meshes/{mesh_id}/variants").json()["sets"][0]["variants"]
            impact = [round(x + 0.01, 6) for x in sites[0]["site"]]
            swap = _request(
                "POST", f"/v1/meshes/{mesh_id}/swap", json.dumps({"impact": impact}).encode()
            )
            health = _request("GET", "/healthz")
            lat_h = asyncio.run(_latencies(port, health, requests))
            lat_s = asyncio.run(_latencies(port, swap, requests))
            rate_h = asyncio.run(_throughput(port, health, connections, seconds))
            rate_s = asyncio.run(_throughput(port, swap, connections, seconds))
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
    return {
        "benchmark": "swap",
        "variants": count,
        "one_connection": {
            "requests": requests,
            "healthz_p50_ms": _ms(lat_h, 0.5),
            "healthz_p99_ms": _ms(lat_h, 0.99),
            "swap_p50_ms": _ms(lat_s, 0.5),
            "swap_p99_ms": _ms(lat_s, 0.99),
            "swap_mean_ms": round(1e3 * statistics.fmean(lat_s), 4),
        },
        "concurrent": {
            "connections": connections,
            "seconds": seconds,
            "healthz_rps": round(rate_h),
            "swap_rps": round(rate_s),
            "ratio": round(rate_s / rate_h, 3),
        },
        "goal": {"ratio": 0.8, "swap_p50_ms": 0.3},
    }


def _wait_ready(http: httpx.Client, proc: subprocess.Popen[bytes], timeout: float = 300) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
            raise RuntimeError(f"cleave serve exited: {err.strip()[-500:]}")
        try:
            if http.get("/readyz").status_code == 200:
                return
        except httpx.TransportError:
            pass
        time.sleep(0.2)
    raise RuntimeError("cleave serve did not become ready")


def _wait_job(http: httpx.Client, location: str, timeout: float = 600) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        job: dict[str, Any] = http.get(location).json()
        if job["status"] == "succeeded":
            return job
        if job["status"] == "failed":
            raise RuntimeError(f"variant build failed: {job['error']}")
        time.sleep(0.1)
    raise RuntimeError("variant build did not finish")
