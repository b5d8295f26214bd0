"""The one ``cleave`` command; each sub-command group lives in its own module."""

from __future__ import annotations

import click

from cleave.cli._base import CleaveGroup
from cleave.cli.fracture import fracture
from cleave.cli.mesh import mesh
from cleave.cli.serve import serve
from cleave.cli.variants import variants
from cleave.cli.warm import warm
from cleave_patterns.cli import pattern


@click.group(cls=CleaveGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="cleave", prog_name="cleave")
def cli() -> None:
    """Cleave: precomputed Voronoi fracture patterns, prepared meshes, fast fracture."""


cli.add_command(pattern)
cli.add_command(fracture)
cli.add_command(mesh)
cli.add_command(serve)
cli.add_command(variants)
cli.add_command(warm)


def main() -> None:
    """Console-script entry point."""
    from cleave.allocator import keep_freed_memory

    keep_freed_memory()
    cli.main(prog_name="cleave")
