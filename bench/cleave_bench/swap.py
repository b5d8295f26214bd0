"""``cleave-bench swap``: swap-lookup latency and throughput over loopback HTTP, against
``GET /healthz`` (the floor: the cheapest route of the same server) in the same run.

The server is a real ``cleave serve`` in its own process (127.0.0.1, a free port, a
temporary store, seeded with the sample mesh); a variant set of the sample is built
through the API. The load generator is a minimal asyncio HTTP/1.1 keep-alive client (so
the client costs little of the 2 cores the server also uses):

* latency: requests on one connection, the two routes taking turns — p50 and p99;
* throughput: ``connections`` concurrent keep-alive connections for ``seconds``, the two
  routes in alternating rounds — median requests/s; swap / healthz is the figure of merit.

Every swap request has a fresh impact (near one of the set's sites); the cases are the
small set by impact, the same with a ``direction``, and a set of ``large`` variants.
"""

from __future__ import annotations

import asyncio
import json
import random
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from cleave_bench.server import served
from cleave_bench.stats import provenance
from cleave_client import Client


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


async def _latencies(port: int, raws: dict[str, list[bytes]], count: int) -> dict[str, list[float]]:
    """``count`` requests of each route on one keep-alive connection, the routes taking
    turns request by request (each time the next of its bodies)."""
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    out: dict[str, list[float]] = {name: [] for name in raws}
    try:
        for i in range(count):
            for name, bodies in raws.items():
                t = time.perf_counter()
                status = await _roundtrip(reader, writer, bodies[i % len(bodies)])
                out[name].append(time.perf_counter() - t)
                if status != 200:
                    raise RuntimeError(f"benchmark request {name} failed with HTTP {status}")
    finally:
        writer.close()
    return out


async def _throughput(port: int, raws: list[bytes], connections: int, seconds: float) -> float:
    stop = time.perf_counter() + seconds
    done = [0]

    async def worker(k: int) -> None:
        reader, writer = await asyncio.open_connection("127.0.0.1", port)
        try:
            i = k
            while time.perf_counter() < stop:
                if await _roundtrip(reader, writer, raws[i % len(raws)]) != 200:
                    raise RuntimeError("benchmark request failed")
                done[0] += 1
                i += 1
        finally:
            writer.close()

    start = time.perf_counter()
    await asyncio.gather(*(worker(k) for k in range(connections)))
    return done[0] / (time.perf_counter() - start)


def _ms(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return round(1e3 * ordered[min(len(ordered) - 1, int(q * len(ordered)))], 4)


def _swaps(mesh_id: str, set_id: str, sites: list[dict[str, Any]], direction: bool) -> list[bytes]:
    """64 swap requests at points near the set's sites (a fresh impact each time)."""
    rng = random.Random(len(sites))
    out = []
    for k in range(64):
        site = sites[k % len(sites)]
        impact = [round(x + rng.uniform(-0.02, 0.02), 6) for x in site["site"]]
        body: dict[str, Any] = {"impact": impact, "set": set_id}
        if direction:
            body["direction"] = [-x for x in site["normal"]]
        out.append(_request("POST", f"/v1/meshes/{mesh_id}/swap", json.dumps(body).encode()))
    return out


def _build(client: Client, count: int, seed: int) -> tuple[str, str, list[dict[str, Any]]]:
    """A variant set of the sample mesh: the mesh ID, the set ID and its variants."""
    built = client.build_variants("sample", "uniform-64", count, seed=seed)
    return built["mesh_id"], built["id"], [dict(v) for v in built["variants"]]


def _case(
    port: int, swaps: list[bytes], requests: int, connections: int, seconds: float, rounds: int
) -> dict[str, Any]:
    health = [_request("GET", "/healthz")]
    lat = asyncio.run(_latencies(port, {"healthz": health, "swap": swaps}, requests))
    rates: dict[str, list[float]] = {"healthz": [], "swap": []}
    for r in range(rounds):  # interleaved, the order alternating
        order = [("healthz", health), ("swap", swaps)]
        for name, raws in order if r % 2 == 0 else order[::-1]:
            rates[name].append(asyncio.run(_throughput(port, raws, connections, seconds)))
    h, w = statistics.median(rates["healthz"]), statistics.median(rates["swap"])
    return {
        "healthz_p50_ms": _ms(lat["healthz"], 0.5),
        "healthz_p99_ms": _ms(lat["healthz"], 0.99),
        "swap_p50_ms": _ms(lat["swap"], 0.5),
        "swap_p99_ms": _ms(lat["swap"], 0.99),
        "healthz_rps": round(h),
        "swap_rps": round(w),
        "ratio": round(w / h, 3),
        "rps_samples": {k: [round(x) for x in v] for k, v in rates.items()},
    }


def run(
    count: int = 16,
    requests: int = 2000,
    connections: int = 32,
    seconds: float = 3.0,
    large: int = 256,
    rounds: int = 3,
) -> dict[str, Any]:
    """Start a server, build variant sets of the sample mesh, measure every case; the
    JSON report."""
    with (
        tempfile.TemporaryDirectory(prefix="cleave-bench-swap-") as tmp,
        served(Path(tmp) / "store") as server,
    ):
        with Client(server.url, timeout=600) as client:
            mesh_id, small, small_sites = _build(client, count, 1)
            plans = [
                (f"{count} variants, impact", small, small_sites, False),
                (f"{count} variants, impact and direction", small, small_sites, True),
            ]
            if large:
                _, big, big_sites = _build(client, large, 2)
                plans.append((f"{large} variants, impact", big, big_sites, False))
        cases = []
        for name, set_id, sites, direction in plans:
            swaps = _swaps(mesh_id, set_id, sites, direction)
            out = _case(server.port, swaps, requests, connections, seconds, rounds)
            cases.append({"case": name, "variants": len(sites), **out})
    return {
        "benchmark": "swap",
        "provenance": provenance(),
        "one_connection_requests": requests,
        "connections": connections,
        "seconds_per_round": seconds,
        "rounds": rounds,
        "cases": cases,
        "goal": {"ratio": 0.8, "swap_p50_ms": 0.3},
    }
