"""``cleave variants …``: build swap variants offline, and pick one as the service does."""

from __future__ import annotations

from pathlib import Path

import click

from cleave.cli._base import emit_json, parse_vec3
from cleave_patterns.progress import progress_bar


@click.group()
def variants() -> None:
    """Swap variants: pre-fractured versions of a mesh, chosen by the nearest impact site."""


@variants.command("build")
@click.argument("mesh", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--pattern", "-p", "pattern_spec", required=True, help="file, built-in name or ID")
@click.option("--count", "-k", type=click.IntRange(1, 256), required=True, help="variants, 1-256")
@click.option("--seed", type=click.IntRange(0), default=0, show_default=True)
@click.option("--radius", type=float, default=None, help="local fracture radius (mesh units)")
@click.option("--scale", type=float, default=None, help="pattern half-size (mesh units)")
@click.option(
    "-o",
    "--output",
    type=click.Path(file_okay=False, path_type=Path),
    required=True,
    help="folder for the GLBs and manifest.json",
)
@click.option("--json", "as_json", is_flag=True, help="print the manifest")
def build(
    mesh: Path,
    pattern_spec: str,
    count: int,
    seed: int,
    radius: float | None,
    scale: float | None,
    output: Path,
    as_json: bool,
) -> None:
    """Fracture MESH at COUNT sites spread over its surface; write GLBs + manifest."""
    from cleave.engine.source.loading import load_prepared, resolve_pattern
    from cleave.variants import build_variants, write_variant_dir

    prepared = load_prepared(mesh)
    pattern = resolve_pattern(pattern_spec)
    with progress_bar(f"{count} variants") as report:
        vset = build_variants(prepared, pattern, count, seed, radius, scale, progress=report)
    manifest = write_variant_dir(vset, output)
    if as_json:
        emit_json(manifest)
    else:
        frags = sum(v.fragments for v in vset.variants)
        click.echo(f"{vset.id}: {count} variants, {frags} fragments in all -> {output}")


@variants.command("pick")
@click.argument("folder", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("--impact", required=True, help="impact point x,y,z (mesh units)")
@click.option("--direction", default=None, help="impact direction dx,dy,dz (optional)")
@click.option("--json", "as_json", is_flag=True, help="print JSON (as the service answers)")
def pick(folder: Path, impact: str, direction: str | None, as_json: bool) -> None:
    """Answer a swap offline exactly as the service does: the nearest variant."""
    from cleave.variants import VariantIndex, read_manifest

    manifest = read_manifest(folder)
    answer = VariantIndex.from_manifest(manifest).pick(
        parse_vec3(impact, "--impact"), parse_vec3(direction, "--direction")
    )
    data = answer.to_json()
    data["file"] = manifest["variants"][answer.index].get("file")
    if as_json:
        emit_json(data)
    else:
        click.echo(f"{answer.variant_id}  (variant {answer.index}, distance {answer.distance:.6g})")
