"""Bounded load: 16 clients fracture (each request new, so computed) against a real
``cleave serve`` with a small queue for a fixed time. Nothing answers 5xx but 503 with
``Retry-After``, every acknowledged stream is whole, and the server's memory levels off
(its RSS in the last third of the run stays near the middle third's)."""

from __future__ import annotations

import itertools
import threading
import time
from collections import Counter
from pathlib import Path

import httpx
import pytest

from cleave.api import frames
from tests.api.test_crash import _serve
from tests.live_server import free_port

CLIENTS = 16
SECONDS = 24.0


def _rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS")


@pytest.mark.slow  # 24 s of load on a real server
def test_sixteen_clients_get_answers_or_503_and_memory_levels_off(tmp_path: Path) -> None:
    port = free_port()
    proc = _serve(tmp_path / "store", port, "--queue-size", "4", "--workers", "2")
    seeds = itertools.count()
    statuses: Counter[int] = Counter()
    problems: list[str] = []
    lock = threading.Lock()
    stop = time.monotonic() + SECONDS

    def client() -> None:
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=60) as http:
            while time.monotonic() < stop:
                with lock:
                    seed = next(seeds)
                body = {"pattern": "uniform-64", "impact": [0.0, 0.0, 0.7], "seed": seed}
                r = http.post("/v1/meshes/sample/fracture", json=body)
                with lock:
                    statuses[r.status_code] += 1
                if r.status_code == 503:
                    if "retry-after" not in r.headers:
                        problems.append("503 without Retry-After")
                    time.sleep(float(r.headers.get("retry-after", "1")) / 4)
                elif r.status_code == 200:
                    got = frames.decode_all(r.content)
                    if got[-1].kind != "TAIL":
                        problems.append(f"stream ended with {got[-1].kind}: {got[-1].meta}")
                else:
                    problems.append(f"{r.status_code}: {r.text[:200]}")

    rss: list[tuple[float, float]] = []
    try:
        threads = [threading.Thread(target=client) for _ in range(CLIENTS)]
        t0 = time.monotonic()
        for t in threads:
            t.start()
        while any(t.is_alive() for t in threads):
            rss.append((time.monotonic() - t0, _rss_mb(proc.pid)))
            time.sleep(0.5)
        for t in threads:
            t.join()
    finally:
        proc.kill()
        proc.wait(timeout=30)
    assert not problems, problems[:5]
    assert statuses[200] >= 20 and set(statuses) <= {200, 503}, statuses
    middle = max(m for t, m in rss if SECONDS / 3 <= t < 2 * SECONDS / 3)
    last = max(m for t, m in rss if t >= 2 * SECONDS / 3)
    print("statuses", dict(statuses), "rss middle", round(middle), "last", round(last))
    assert last <= 1.2 * middle + 64, (middle, last, statuses)
