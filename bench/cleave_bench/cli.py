"""``cleave-bench``: run a benchmark, write its JSON, render its table."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import click


def emit_json(data: Any) -> None:
    """Print ``data`` as indented JSON on stdout."""
    click.echo(json.dumps(data, indent=2, sort_keys=True, allow_nan=False))


def _write(report: dict[str, Any], out: Path | None) -> None:
    text = json.dumps(report, indent=2, sort_keys=True, allow_nan=False)
    if out is None:
        click.echo(text)
    else:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text + "\n")
        click.echo(f"cleave-bench: wrote {out}", err=True)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
def cli() -> None:
    """Cleave's benchmarks; each measures its baseline in the same run, interleaved."""


@cli.command("fracture")
@click.option("--rounds", default=7, show_default=True, type=click.IntRange(5, 100))
@click.option("--case", "cases", multiple=True, help="only these cases (repeatable)")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None)
def fracture_cmd(rounds: int, cases: tuple[str, ...], out: Path | None) -> None:
    """The engine vs the culled naive boolean and the manifold3d pipeline."""
    from cleave_bench.fracture import run

    _write(run(rounds, cases), out)


@cli.command("patterns")
@click.option("--rounds", default=7, show_default=True, type=click.IntRange(5, 100))
@click.option("--sizes", default="200,1000,5000", show_default=True, help="cell counts")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None)
def patterns_cmd(rounds: int, sizes: str, out: Path | None) -> None:
    """Pattern generation: cells/s vs voro++ (when installed) and scipy, interleaved."""
    from cleave_bench.patterns import run

    try:
        counts = [int(s) for s in sizes.split(",") if s.strip()]
    except ValueError:
        raise click.BadParameter(
            f"not a list of integers: {sizes!r}", param_hint="--sizes"
        ) from None
    if not counts or min(counts) < 4:
        raise click.BadParameter("cell counts must be >= 4", param_hint="--sizes")
    _write(run(counts, rounds), out)


@cli.command("swap")
@click.option("--count", default=16, show_default=True, type=click.IntRange(1, 256))
@click.option("--requests", default=2000, show_default=True, type=click.IntRange(10, 10**6))
@click.option("--connections", default=32, show_default=True, type=click.IntRange(1, 1024))
@click.option("--seconds", default=3.0, show_default=True, type=click.FloatRange(0.5, 600))
@click.option("--large", default=256, show_default=True, type=click.IntRange(0, 256))
@click.option("--rounds", default=3, show_default=True, type=click.IntRange(1, 50))
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None)
def swap_cmd(
    count: int,
    requests: int,
    connections: int,
    seconds: float,
    large: int,
    rounds: int,
    out: Path | None,
) -> None:
    """Swap lookups over loopback HTTP vs GET /healthz: p50/p99 and requests/s."""
    from cleave_bench.swap import run

    _write(run(count, requests, connections, seconds, large, rounds), out)


@cli.command("table")
@click.argument("report", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option(
    "--doc",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    default=None,
    help="fill this page's <!-- bench:NAME --> block instead of printing",
)
def table_cmd(report: Path, doc: Path | None) -> None:
    """A benchmark JSON as a Markdown table."""
    from cleave_bench.table import fill, table

    data = json.loads(report.read_text())
    body = table(data)
    if doc is None:
        click.echo(body)
        return
    doc.write_text(fill(doc.read_text(), data["benchmark"], body))
    click.echo(f"cleave-bench: filled {doc}", err=True)


def _add_service() -> None:
    from cleave_bench.service import service

    cli.add_command(service)


_add_service()


def main() -> None:
    """Console-script entry point."""
    try:
        cli.main(prog_name="cleave-bench", standalone_mode=True)
    except KeyboardInterrupt:
        sys.exit(130)
