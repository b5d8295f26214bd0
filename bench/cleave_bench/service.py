"""``cleave-bench service``: the HTTP layer's overhead, over loopback, in one run.

A server (``cleave serve`` in a child process: 127.0.0.1, a free port, a temporary
store) is started, so client and server do not share an interpreter; the bunny is
uploaded and prepared through the API. For the built-in ``uniform-200`` pattern at
the bounding-box centre (the same case as ``cleave-bench fracture``), each repeat uses
a new seed (so nothing is cached) and measures

* in process: ``cleave.engine.fracture_stream`` with every fragment's GLB made, the
  service's own work per request — time to the first and to the last fragment;
* over HTTP: ``POST /v1/meshes/{id}/fracture`` streamed — time to the first ``FRAG``
  frame and to the last, at the client;

then requests/s for a cached result (GLB and replayed stream) on one connection, and
last the server under load (:func:`load`): ``--clients`` concurrent clients for
``--seconds``, each repeating fracture (a fresh seed every time, streamed to the end),
result GLB, result JSON, result GLB, against the results stored so far. It reports
p50/p90/p99/max latency and requests/s per route, the status counts, which must be 2xx
or 503 with ``Retry-After`` (a client honours it, at most 1 s), and the server's RSS at
the start and end of the load (and its peak, sampled every 0.5 s).
"""

from __future__ import annotations

import asyncio
import dataclasses
import itertools
import math
import statistics
import tempfile
import threading
import time
from collections import Counter, defaultdict
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from cleave_bench.server import served

if TYPE_CHECKING:
    import httpx

    from cleave.prep.model import PreparedMesh
    from cleave_patterns import Pattern


def _median_ms(values: list[float]) -> float:
    return round(1e3 * statistics.median(values), 3)


@dataclasses.dataclass(frozen=True)
class _Request:
    """The measured request: the mesh the server prepared (and its artifact, for the
    in-process side), the pattern, and the placement at the bounding-box centre."""

    mesh_id: str
    prepared: PreparedMesh
    pattern: Pattern
    centre: list[float]
    direction: list[float]
    scale: float

    @property
    def url(self) -> str:
        return f"/v1/meshes/{self.mesh_id}/fracture"

    def body(self, seed: int) -> dict[str, Any]:
        return {
            "pattern": "uniform-200",
            "impact": self.centre,
            "direction": self.direction,
            "scale": self.scale,
            "seed": seed,
        }


@dataclasses.dataclass
class _Samples:
    """The seconds measured per repeat, and the fragment counts seen."""

    eng_first: list[float] = dataclasses.field(default_factory=list)
    eng_last: list[float] = dataclasses.field(default_factory=list)
    http_first: list[float] = dataclasses.field(default_factory=list)
    http_last: list[float] = dataclasses.field(default_factory=list)
    http_done: list[float] = dataclasses.field(default_factory=list)
    transport_first: list[float] = dataclasses.field(default_factory=list)
    transport_last: list[float] = dataclasses.field(default_factory=list)
    counts: set[int] = dataclasses.field(default_factory=set)
    result_ids: list[str] = dataclasses.field(default_factory=list)


@dataclasses.dataclass(frozen=True)
class _Streamed:
    """One streamed fracture as the client saw it: seconds to the first and last
    ``FRAG`` frame (None without one) and to the end, the server's own timings, the
    fragments received and the result ID."""

    first: float | None
    last: float | None
    done: float
    server_timings: dict[str, float]
    fragments: int
    result_id: str


def run(
    mesh: Path, repeats: int, cached_seconds: float, clients: int = 32, seconds: float = 15.0
) -> dict[str, Any]:
    """Every figure of ``cleave-bench service`` (no load part with ``clients=0``)."""
    import httpx

    with (
        tempfile.TemporaryDirectory(prefix="cleave-bench-") as tmp,
        served(Path(tmp) / "store", 180) as server,
    ):
        http = httpx.Client(base_url=server.url, timeout=300)
        t = time.perf_counter()
        mesh_id = _prepare(server.url, mesh)
        prepare_s = time.perf_counter() - t
        request = _request(http, mesh_id)
        _warm(http, request)
        samples = _measure(http, request, repeats)
        cached = _cached_rates(http, request, cached_seconds)
        http.close()
        loaded = None
        if clients:
            loaded = load(
                server.url,
                server.pid,
                request.url,
                request.body,
                samples.result_ids,
                clients,
                seconds,
            )
    report = _report(mesh, repeats, prepare_s, samples, cached)
    if loaded is not None:
        report["load"] = loaded
    return report


def _prepare(url: str, mesh: Path) -> str:
    """Upload ``mesh`` with the Python client and wait for its preparation; the mesh ID."""
    from cleave_client import CleaveClientError, Client

    try:
        with Client(url, timeout=600) as client:
            return str(client.upload_mesh(mesh.read_bytes(), format="obj")["id"])
    except (CleaveClientError, OSError) as exc:
        raise click.ClickException(f"preparing {mesh.name} failed: {exc}") from None


def _request(http: httpx.Client, mesh_id: str) -> _Request:
    """The request to measure on the prepared mesh ``mesh_id``."""
    import numpy as np

    from cleave.prep import from_bytes
    from cleave_patterns import build

    # The in-process side cuts the very artifact the server stored.
    prepared = from_bytes(http.get(f"/v1/meshes/{mesh_id}/file").content)
    pattern = build("uniform-200")
    lo, hi = (np.asarray(b) for b in prepared.bounds)
    centre = [float(x) for x in 0.5 * (lo + hi)]
    scale = 0.75 * float(np.max(hi - lo))
    return _Request(mesh_id, prepared, pattern, centre, [0.0, 0.0, 1.0], scale)


def _warm(http: httpx.Client, request: _Request) -> None:
    """Fracture once on both sides (seed 0), so the repeats measure warm code."""
    from cleave.engine import FractureRequest, fracture_stream

    list(
        fracture_stream(
            request.prepared,
            request.pattern,
            FractureRequest(request.centre, request.direction, None, request.scale, 0),
        ).fragments()
    )
    warm = http.post(request.url, json=request.body(0))
    warm.raise_for_status()
    http.get(f"/v1/results/{warm.headers['cleave-result']}")  # waits for the store write


def _measure(http: httpx.Client, request: _Request, repeats: int) -> _Samples:
    """``repeats`` fractures with fresh seeds, each in process and then over HTTP."""
    samples = _Samples()
    for i in range(repeats):
        seed = 1000 + i
        first, last, n = _in_process(request, seed)
        samples.eng_last.append(last)
        samples.eng_first.append(first or samples.eng_last[-1])
        samples.counts.add(n)

        streamed = _over_http(http, request, seed)
        samples.http_done.append(streamed.done)
        samples.http_first.append(streamed.first or samples.http_done[-1])
        samples.http_last.append(streamed.last or samples.http_done[-1])
        # The same request timed by the server: the difference is what HTTP adds
        # (request parsing, routing, framing, loopback transfer, client decoding).
        timings = streamed.server_timings
        samples.transport_first.append(samples.http_first[-1] - timings["first_fragment"])
        samples.transport_last.append(samples.http_last[-1] - timings["last_fragment"])
        if streamed.fragments != n:
            raise click.ClickException(f"HTTP gave {streamed.fragments} fragments, in process {n}")
        samples.result_ids.append(streamed.result_id)
        # The background store write must not overlap the next timing.
        http.get(f"/v1/results/{streamed.result_id}").raise_for_status()
    return samples


def _in_process(request: _Request, seed: int) -> tuple[float | None, float, int]:
    """``fracture_stream`` with every fragment's GLB and metadata made: seconds to the
    first fragment (None without one) and to the last, and the fragment count."""
    from cleave.engine import FractureOptions, FractureRequest, fracture_stream

    t0 = time.perf_counter()
    stream = fracture_stream(
        request.prepared,
        request.pattern,
        FractureRequest(
            request.centre, request.direction, None, request.scale, seed, FractureOptions()
        ),
    )
    first = None
    n = 0
    for frag in stream.fragments():
        frag.to_glb()
        frag.metadata()
        n += 1
        if first is None:
            first = time.perf_counter() - t0
    return first, time.perf_counter() - t0, n


def _over_http(http: httpx.Client, request: _Request, seed: int) -> _Streamed:
    """The fracture request streamed, timed at the client."""
    from cleave.api import frames

    decoder = frames.FrameDecoder()
    t0 = time.perf_counter()
    first_frag = last_frag = None
    server_timings: dict[str, float] = {}
    got = 0
    with http.stream("POST", request.url, json=request.body(seed)) as resp:
        resp.raise_for_status()
        rid = resp.headers["cleave-result"]
        for chunk in resp.iter_bytes():
            for frame in decoder.feed(chunk):
                if frame.kind == "FRAG":
                    got += 1
                    last_frag = time.perf_counter() - t0
                    if first_frag is None:
                        first_frag = last_frag
                elif frame.kind == "TAIL":
                    server_timings = frame.meta["timings"]
                elif frame.kind == "FAIL":
                    raise click.ClickException(f"fracture failed: {frame.meta}")
    return _Streamed(first_frag, last_frag, time.perf_counter() - t0, server_timings, got, rid)


def _cached_rates(http: httpx.Client, request: _Request, seconds: float) -> dict[str, Any]:
    """Requests/s for a stored result on one connection, as a GLB and as a replayed
    stream, each for ``seconds``."""
    from cleave.api import frames

    cached: dict[str, Any] = {}
    for label, accept in (("glb", "model/gltf-binary"), ("stream", frames.MEDIA_TYPE)):
        http.post(
            request.url, json=request.body(1000), headers={"accept": accept}
        ).raise_for_status()
        done = 0
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            r = http.post(request.url, json=request.body(1000), headers={"accept": accept})
            r.raise_for_status()
            done += 1
        elapsed = time.perf_counter() - t0
        cached[label] = {"requests_per_s": round(done / elapsed, 1), "bytes": len(r.content)}
    return cached


#: One client's repeating sequence of routes.
MIX = ("fracture", "result_glb", "result", "result_glb")
#: The longest a client waits on a 503's ``Retry-After``.
MAX_BACKOFF_S = 1.0


@dataclasses.dataclass
class _Seen:
    """What the load clients saw: per route the latencies (s) of 2xx answers and the
    statuses; and anything outside the contract (``violations``)."""

    latencies: defaultdict[str, list[float]] = dataclasses.field(
        default_factory=lambda: defaultdict(list)
    )
    statuses: defaultdict[str, Counter[str]] = dataclasses.field(
        default_factory=lambda: defaultdict(Counter)
    )
    violations: list[str] = dataclasses.field(default_factory=list)

    def record(self, route: str, status: int, seconds: float, problem: str | None) -> None:
        """One answered request (``problem``: why it breaks the contract, if it does)."""
        self.statuses[route][str(status)] += 1
        if problem is not None:
            if len(self.violations) < 20:
                self.violations.append(f"{route}: {problem}")
        elif 200 <= status < 300:
            self.latencies[route].append(seconds)


@dataclasses.dataclass(frozen=True)
class _Target:
    """What the load clients request: the fracture route with a body per seed, and the
    stored results to read."""

    fracture_path: str
    body: Callable[[int], dict[str, Any]]
    stored: list[str]
    seeds: Iterator[int]


def load(
    url: str,
    pid: int | None,
    fracture_path: str,
    body: Callable[[int], dict[str, Any]],
    stored: list[str],
    clients: int,
    seconds: float,
) -> dict[str, Any]:
    """``clients`` concurrent clients on ``url`` for ``seconds`` (see the module
    docstring); ``stored``: result IDs to read (at least one)."""
    if not stored:
        raise click.ClickException("the load needs a stored result to read")
    target = _Target(fracture_path, body, list(stored), itertools.count(1_000_000))
    rss = _RssSampler(pid)
    rss.start()
    t0 = time.perf_counter()
    seen = asyncio.run(_load_clients(url, target, clients, seconds))
    elapsed = time.perf_counter() - t0
    return _load_report(seen, clients, elapsed, rss.stop())


async def _load_clients(url: str, target: _Target, clients: int, seconds: float) -> _Seen:
    import httpx

    seen = _Seen()
    deadline = time.monotonic() + seconds
    limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
    async with httpx.AsyncClient(base_url=url, timeout=300, limits=limits) as http:
        await asyncio.gather(*(_client(http, target, i, deadline, seen) for i in range(clients)))
    return seen


async def _client(
    http: httpx.AsyncClient, target: _Target, start: int, deadline: float, seen: _Seen
) -> None:
    """One client: the routes of :data:`MIX` in turn (each client starts elsewhere in it)
    until ``deadline``."""
    import httpx

    for step in itertools.count(start):
        if time.monotonic() >= deadline:
            return
        route = MIX[step % len(MIX)]
        t0 = time.perf_counter()
        try:
            status, retry_after, problem = await _send(http, target, route, step)
        except httpx.HTTPError as exc:
            seen.record(route, 0, time.perf_counter() - t0, f"{type(exc).__name__}: {exc}")
            continue
        seen.record(route, status, time.perf_counter() - t0, problem)
        if retry_after is not None:
            await asyncio.sleep(min(retry_after, MAX_BACKOFF_S, deadline - time.monotonic()))


async def _send(
    http: httpx.AsyncClient, target: _Target, route: str, step: int
) -> tuple[int, float | None, str | None]:
    """One request of ``route``: its status, a 503's ``Retry-After`` seconds, and what
    breaks the contract (None if nothing)."""
    if route == "fracture":
        status, headers, problem = await _send_fracture(http, target)
    else:
        rid = target.stored[step % len(target.stored)]
        path = f"/v1/results/{rid}/glb" if route == "result_glb" else f"/v1/results/{rid}"
        r = await http.get(path)
        status, headers, problem = r.status_code, r.headers, None
    if status == 503:
        try:
            return status, max(0.0, float(headers["retry-after"])), None
        except (KeyError, ValueError):
            return status, None, "503 without a valid Retry-After"
    if problem is None and not 200 <= status < 300:
        problem = f"status {status}"
    return status, None, problem


async def _send_fracture(
    http: httpx.AsyncClient, target: _Target
) -> tuple[int, httpx.Headers, str | None]:
    """A fracture with a fresh seed, streamed to its end; a 200 must end with ``TAIL``
    (the result is stored and then readable)."""
    from cleave.api import frames

    decoder = frames.FrameDecoder()
    last = None
    body = target.body(next(target.seeds))
    async with http.stream("POST", target.fracture_path, json=body) as r:
        if r.status_code != 200:
            await r.aread()  # a problem (JSON), not frames
            return r.status_code, r.headers, None
        try:
            async for chunk in r.aiter_bytes():
                for frame in decoder.feed(chunk):
                    last = frame
        except frames.FrameError as exc:
            return r.status_code, r.headers, f"unreadable stream: {exc}"
        if last is None or last.kind != "TAIL":
            return r.status_code, r.headers, f"stream ended with {last.kind if last else 'nothing'}"
        target.stored.append(r.headers["cleave-result"])  # readable by the next GETs
        return r.status_code, r.headers, None


def _rss_mb(pid: int | None) -> float | None:
    """``VmRSS`` of ``pid`` in MB (None when it cannot be read)."""
    if pid is None:
        return None
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return round(int(line.split()[1]) / 1024, 1)
    except (OSError, ValueError, IndexError):
        pass
    return None


class _RssSampler:
    """The server's RSS every 0.5 s on a thread, from :meth:`start` to :meth:`stop`."""

    def __init__(self, pid: int | None) -> None:
        self.pid = pid
        self.samples: list[float] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="rss", daemon=True)

    def start(self) -> None:
        """Take the first sample, then sample in the background."""
        self._sample()
        self._thread.start()

    def stop(self) -> dict[str, float | None]:
        """Take the last sample; start, end and peak RSS in MB (None when unreadable)."""
        self._stop.set()
        self._thread.join(timeout=5)
        start = self.samples[0] if self.samples else None
        self._sample()
        end = self.samples[-1] if self.samples else None
        return {"start": start, "end": end, "max": max(self.samples, default=None)}

    def _run(self) -> None:
        while not self._stop.wait(0.5):
            self._sample()

    def _sample(self) -> None:
        value = _rss_mb(self.pid)
        if value is not None:
            self.samples.append(value)


def _percentiles_ms(values: list[float]) -> dict[str, float | None]:
    """Nearest-rank p50, p90, p99 and the maximum, in ms (None without values)."""
    ordered = sorted(values)

    def rank(q: float) -> float | None:
        if not ordered:
            return None
        return round(1e3 * ordered[max(0, math.ceil(q * len(ordered)) - 1)], 3)

    return {"p50": rank(0.50), "p90": rank(0.90), "p99": rank(0.99), "max": rank(1.0)}


def _load_report(
    seen: _Seen, clients: int, elapsed: float, rss: dict[str, float | None]
) -> dict[str, Any]:
    routes = {
        route: {
            "ok": len(seen.latencies[route]),
            "ok_per_s": round(len(seen.latencies[route]) / elapsed, 2),
            "latency_ms": _percentiles_ms(seen.latencies[route]),
            "statuses": dict(sorted(seen.statuses[route].items())),
        }
        for route in sorted(set(MIX))
    }
    statuses: Counter[str] = Counter()
    for counts in seen.statuses.values():
        statuses.update(counts)
    return {
        "clients": clients,
        "seconds": round(elapsed, 3),
        "mix": list(MIX),
        "routes": routes,
        "ok_per_s": round(sum(len(v) for v in seen.latencies.values()) / elapsed, 2),
        "statuses": dict(sorted(statuses.items())),
        "violations": seen.violations,
        "server_rss_mb": rss,
    }


def _report(
    mesh: Path, repeats: int, prepare_s: float, samples: _Samples, cached: dict[str, Any]
) -> dict[str, Any]:
    """The JSON report: medians of the samples and the overhead HTTP adds."""
    report: dict[str, Any] = {
        "mesh": mesh.name,
        "pattern": "uniform-200",
        "repeats": repeats,
        "fragments": sorted(samples.counts),
        "prepare_over_http_s": round(prepare_s, 3),
        "in_process_ms": {
            "first_fragment": _median_ms(samples.eng_first),
            "last_fragment": _median_ms(samples.eng_last),
        },
        "http_ms": {
            "first_fragment": _median_ms(samples.http_first),
            "last_fragment": _median_ms(samples.http_last),
            "stream_end": _median_ms(samples.http_done),
        },
        "cached_result": cached,
    }
    eng, web = report["in_process_ms"], report["http_ms"]
    report["http_overhead_ms"] = {
        "vs_in_process_first_fragment": round(web["first_fragment"] - eng["first_fragment"], 3),
        "vs_in_process_last_fragment": round(web["last_fragment"] - eng["last_fragment"], 3),
        "last_fragment_ratio": round(web["last_fragment"] / eng["last_fragment"], 3),
        "client_minus_server_first_fragment": _median_ms(samples.transport_first),
        "client_minus_server_last_fragment": _median_ms(samples.transport_last),
    }
    report["note"] = (
        "vs_in_process compares medians of separate runs (sensitive to machine load); "
        "client_minus_server is measured on each request against the server's own timing"
    )
    return report


@click.command("service")
@click.option("--repeats", default=7, show_default=True, type=click.IntRange(1, 100))
@click.option(
    "--mesh",
    "mesh_path",
    default=None,
    type=click.Path(exists=True, dir_okay=False),
    help="mesh to fracture (default: ../shared/meshes/stanford-bunny.obj)",
)
@click.option("--cached-seconds", default=3.0, show_default=True, type=click.FloatRange(0.2, 60))
@click.option(
    "--clients",
    default=32,
    show_default=True,
    type=click.IntRange(0, 1024),
    help="concurrent clients of the load part (0: none)",
)
@click.option(
    "--seconds",
    default=15.0,
    show_default=True,
    type=click.FloatRange(0.5, 3600),
    help="how long the load part runs",
)
def service(
    repeats: int, mesh_path: str | None, cached_seconds: float, clients: int, seconds: float
) -> None:
    """HTTP service: time to first/last fragment frame vs in-process; cached requests/s;
    latency percentiles, statuses and RSS under concurrent load (fails on a status
    other than 2xx or 503 with Retry-After)."""
    from cleave_bench.cli import emit_json
    from cleave_bench.meshes import mesh_path as shared_mesh

    path = Path(mesh_path) if mesh_path else shared_mesh("stanford-bunny.obj")
    report = run(path, repeats, cached_seconds, clients, seconds)
    emit_json(report)
    violations = report.get("load", {}).get("violations")
    if violations:
        raise click.ClickException(f"under load: {'; '.join(violations)}")
