"""Crash safety: fractures stream from a real ``cleave serve`` that is killed with SIGKILL
at random moments, again and again, on one store. Every result whose stream reached its
``TAIL`` (acknowledged) is there after each restart with the same bytes, and nothing
stored is torn (every listed result and its fragments read back whole)."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import pytest

from cleave.api import frames
from tests.live_server import free_port

KILLS = 4


def _serve(store: Path, port: int, *options: str) -> subprocess.Popen[bytes]:
    cmd = [sys.executable, "-m", "cleave.cli", "serve", "--port", str(port), "--store", str(store)]
    cmd += list(options)
    env = {**os.environ, "CLEAVE_ENGINE_THREADS": "1"}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        assert proc.poll() is None, "the server exited during start-up"
        try:
            if httpx.get(f"http://127.0.0.1:{port}/readyz", timeout=1).status_code == 200:
                return proc
        except httpx.HTTPError:
            pass
        time.sleep(0.1)
    proc.kill()
    raise AssertionError("the server did not become ready")


def _stream_until_killed(base: str, seeds: list[int], acked: dict[str, int]) -> None:
    """Fracture the sample with fresh seeds until the server dies; record every result
    whose stream ended with TAIL."""
    with httpx.Client(base_url=base, timeout=30) as http:
        for seed in seeds:
            body = {"pattern": "uniform-64", "impact": [0.0, 0.0, 0.7], "seed": seed}
            try:
                r = http.post("/v1/meshes/sample/fracture", json=body)
            except httpx.HTTPError:
                return
            if r.status_code != 200:
                return
            try:
                got = frames.decode_all(r.content)
            except Exception:  # a stream cut by the kill: not acknowledged
                return
            if got and got[-1].kind == "TAIL":
                acked[got[0].meta["result"]] = seed


@pytest.mark.slow  # four kills and restarts of a real server
def test_acknowledged_results_survive_sigkill(tmp_path: Path) -> None:
    store = tmp_path / "store"
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    rng = random.Random(7)
    acked: dict[str, int] = {}
    known: dict[str, bytes] = {}
    procs: list[subprocess.Popen[bytes]] = []
    try:
        _kill_and_restart(store, port, base, rng, acked, known, procs)
    finally:
        for p in procs:  # a failed check leaves no server behind
            if p.poll() is None:
                p.kill()
                p.wait(timeout=30)


def _kill_and_restart(
    store: Path,
    port: int,
    base: str,
    rng: random.Random,
    acked: dict[str, int],
    known: dict[str, bytes],
    procs: list[subprocess.Popen[bytes]],
) -> None:
    next_seed = 0
    for _ in range(KILLS):
        proc = _serve(store, port)
        procs.append(proc)
        with httpx.Client(base_url=base, timeout=30) as http:
            for rid in acked:  # everything acknowledged so far, unchanged after the kill
                r = http.get(f"/v1/results/{rid}/glb")
                assert r.status_code == 200, (rid, r.text)
                assert known.setdefault(rid, r.content) == r.content
        seeds = [[next_seed + 2 * i + k for i in range(50)] for k in (0, 1)]
        next_seed += 100
        workers = [
            threading.Thread(target=_stream_until_killed, args=(base, s, acked)) for s in seeds
        ]
        for w in workers:
            w.start()
        time.sleep(rng.uniform(1.0, 3.0))
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        for w in workers:
            w.join(timeout=60)
    proc = _serve(store, port)
    procs.append(proc)
    try:
        with httpx.Client(base_url=base, timeout=30) as http:
            assert len(acked) >= KILLS, acked  # the kills did not all come before any TAIL
            for rid in acked:
                r = http.get(f"/v1/results/{rid}/glb")
                assert r.status_code == 200 and known.setdefault(rid, r.content) == r.content
                meta = http.get(f"/v1/results/{rid}").json()
                for fid in meta["fragments"]:  # nothing torn: every fragment reads back
                    f = http.get(f"/v1/fragments/{fid}/glb")
                    assert f.status_code == 200 and f.content[:4] == b"glTF"
    finally:
        proc.terminate()
        proc.wait(timeout=30)
