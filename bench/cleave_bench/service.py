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

then requests/s for a cached result (GLB and replayed stream) on one connection.
"""

from __future__ import annotations

import dataclasses
import statistics
import tempfile
import time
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


def run(mesh: Path, repeats: int, cached_seconds: float) -> dict[str, Any]:
    """Every figure of ``cleave-bench service``."""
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
    return _report(mesh, repeats, prepare_s, samples, cached)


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
def service(repeats: int, mesh_path: str | None, cached_seconds: float) -> None:
    """HTTP service: time to first/last fragment frame vs in-process; cached requests/s."""
    from cleave_bench.cli import emit_json
    from cleave_bench.meshes import mesh_path as shared_mesh

    path = Path(mesh_path) if mesh_path else shared_mesh("stanford-bunny.obj")
    emit_json(run(path, repeats, cached_seconds))
