"""``cleave bench …``: benchmarks that print figures (never run as tests).

Each benchmark measures its baseline in the same run and reports a ratio.
"""

from __future__ import annotations

import click

from cleave.api.bench import service
from cleave.cli._base import emit_json


@click.group()
def bench() -> None:
    """Run a benchmark and print its figures as JSON."""


@bench.command("patterns")
@click.option("--repeats", default=5, show_default=True, type=click.IntRange(1, 100))
@click.option("--sizes", default="200,1000,5000", show_default=True, help="cell counts")
def bench_patterns(repeats: int, sizes: str) -> None:
    """Pattern generation: cells/s for N cells vs scipy Delaunay + HalfspaceIntersection."""
    from cleave_patterns.bench import run

    try:
        counts = [int(s) for s in sizes.split(",") if s.strip()]
    except ValueError:
        raise click.BadParameter(
            f"not a list of integers: {sizes!r}", param_hint="--sizes"
        ) from None
    if not counts or min(counts) < 4:
        raise click.BadParameter("cell counts must be >= 4", param_hint="--sizes")
    emit_json(run(counts, repeats))


@bench.command("fracture")
@click.option("--repeats", default=9, show_default=True, type=click.IntRange(1, 100))
@click.option(
    "--mesh",
    "mesh_path",
    default=None,
    type=click.Path(exists=True, dir_okay=False),
    help="mesh to fracture (default: ../shared/meshes/stanford-bunny.obj)",
)
@click.option("--json", "as_json", is_flag=True, help="print JSON only")
def bench_fracture(repeats: int, mesh_path: str | None, as_json: bool) -> None:
    """Fracture: Cleave vs manifold3d ``mesh ^ hull(cell)`` for every cell, same run."""
    from pathlib import Path

    from cleave.engine.bench import default_mesh, run

    path = Path(mesh_path) if mesh_path else default_mesh()
    report = run(path, repeats)
    if as_json:
        emit_json(report)
        return
    click.echo(
        f"{report['mesh']}: Cleave on {report['engine_threads']} engine thread(s) "
        "(CLEAVE_ENGINE_THREADS); manifold3d on its own threads"
    )
    for c in report["cases"]:
        click.echo(
            f"{c['case']:>13}: naive {c['naive_ms']:9.1f} ms  cleave {c['cleave_ms']:7.1f} ms  "
            f"ratio {c['ratio']:6.1f}x  fragments {c['fragments']:4d}  "
            f"triangles {c['triangles']:7d}  mesh {c['mesh_triangles']} tris  "
            f"(CPU: naive {c['naive_cpu_ms']:.0f} ms, cleave {c['cleave_cpu_ms']:.0f} ms)"
        )


bench.add_command(service)


@bench.command("swap")
@click.option(
    "--count",
    default=16,
    show_default=True,
    type=click.IntRange(1, 256),
    help="variants of the sample mesh",
)
@click.option(
    "--requests",
    default=2000,
    show_default=True,
    type=click.IntRange(10, 10**6),
    help="sequential requests per latency series",
)
@click.option("--connections", default=32, show_default=True, type=click.IntRange(1, 1024))
@click.option("--seconds", default=5.0, show_default=True, type=click.FloatRange(0.5, 600))
def bench_swap(count: int, requests: int, connections: int, seconds: float) -> None:
    """Swap lookups over loopback HTTP vs GET /healthz: p50/p99 and requests/s."""
    from cleave.api.bench_swap import run

    emit_json(run(count, requests, connections, seconds))
