"""The one ``cleave`` command; each sub-command group lives in its own module."""

from __future__ import annotations

import click
from cleave_patterns.cli import pattern

from cleave.cli._base import CleaveGroup


@click.group(cls=CleaveGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="cleave", prog_name="cleave")
def cli() -> None:
    """Cleave: precomputed Voronoi fracture patterns, prepared meshes, fast fracture."""


cli.add_command(pattern)


def main() -> None:
    """Console-script entry point."""
    cli.main(prog_name="cleave")
