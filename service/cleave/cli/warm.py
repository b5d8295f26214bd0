"""``cleave warm``: compile every kernel into numba's cache before the first server start."""

from __future__ import annotations

import time

import click

from cleave.cli._base import emit_json


@click.command("warm")
@click.option("--json", "as_json", is_flag=True, help="print the seconds per step as JSON")
def warm(as_json: bool) -> None:
    """Compile (or load from the cache) the kernels the service runs, saying what it does.

    A fresh checkout compiles for a few minutes; later runs load the cache in seconds.
    ``make setup`` runs it, so that neither ``make run`` nor the tests compile.
    """
    from cleave.api.sample import FINE_SUBDIVISIONS, SAMPLE_FILENAME, sample_obj
    from cleave.engine.warmup import compile_all

    t = time.perf_counter()

    def say(line: str) -> None:
        click.echo(f"cleave warm [{time.perf_counter() - t:6.1f} s] {line}", err=True)

    say("compiling the kernels into numba's cache (a few minutes the first time)")
    seconds = compile_all(sample_obj(), SAMPLE_FILENAME, say, sample_obj(FINE_SUBDIVISIONS))
    say("done")
    if as_json:
        emit_json(seconds)
