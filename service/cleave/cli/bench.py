"""``cleave bench …``: benchmarks that print figures (never run as tests).

Each benchmark measures its baseline in the same run and reports a ratio.
"""

from __future__ import annotations

import click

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
