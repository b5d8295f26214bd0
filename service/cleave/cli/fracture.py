"""``cleave fracture``: fracture a mesh with a pattern at an impact; write a GLB."""

from __future__ import annotations

import base64
import time
from pathlib import Path

import click

from cleave.cli._base import emit_json, option_with_default, parse_vec3


@click.command("fracture")
@click.argument("mesh", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--pattern", "-p", "pattern_spec", required=True, help="file, built-in name or ID")
@click.option("--impact", required=True, help="impact point x,y,z (mesh units)")
@click.option(
    "--direction", default=None, help="impact direction dx,dy,dz (default: inward normal)"
)
@click.option("--radius", type=float, default=None, help="break only cells within this distance")
@click.option("--scale", type=float, default=None, help="pattern half-size (mesh units)")
@click.option("--seed", type=click.IntRange(0), default=0, show_default=True)
@click.option("--density", type=float, default=1000.0, show_default=True)
@option_with_default(
    "--hull-vertices", click.IntRange(4, 255), 64, "vertex budget of each collision shape"
)
@option_with_default(
    "--max-hulls", click.IntRange(1, 256), 128, "most collision shapes per fragment"
)
@click.option("--uv-scale", type=float, default=1.0, show_default=True, help="interior UV scale")
@click.option("--interior-name", default=None, help="name of the cut faces' material")
@click.option(
    "--interior-colour",
    default=None,
    help="cut faces' base colour r,g,b[,a] in [0, 1] (default: the mesh's, else brown)",
)
@click.option(
    "--interior-texture",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    default=None,
    help="cut faces' base-colour texture (PNG or JPEG)",
)
@click.option(
    "--compact", is_flag=True, help="quantized, meshopt-compressed GLB (a decoder is needed)"
)
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), required=True)
@click.option("--json", "as_json", is_flag=True, help="print a JSON summary")
def fracture(
    mesh: Path,
    pattern_spec: str,
    impact: str,
    direction: str | None,
    radius: float | None,
    scale: float | None,
    seed: int,
    density: float,
    hull_vertices: int,
    max_hulls: int,
    uv_scale: float,
    interior_name: str | None,
    interior_colour: str | None,
    interior_texture: Path | None,
    compact: bool,
    output: Path,
    as_json: bool,
) -> None:
    """Fracture MESH (raw mesh, prepared on the fly, or a prepared artifact) into a GLB."""
    from cleave.engine import FractureOptions, FractureRequest
    from cleave.engine import fracture as run
    from cleave.engine.source.loading import load_prepared, resolve_pattern

    t0 = time.perf_counter()
    prepared = load_prepared(mesh)
    t_prep = time.perf_counter() - t0
    pattern = resolve_pattern(pattern_spec)
    opts = FractureOptions(
        density=density,
        hull_vertices=hull_vertices,
        max_hulls=max_hulls,
        interior_uv_scale=uv_scale,
        interior_name=interior_name,
        interior_colour=_colour(interior_colour),
        interior_texture=(
            None
            if interior_texture is None
            else base64.b64encode(interior_texture.read_bytes()).decode()
        ),
        compact=compact,
    )
    point = parse_vec3(impact, "--impact")
    if point is None:  # click makes --impact required
        raise click.UsageError("--impact is required")
    t1 = time.perf_counter()
    result = run(
        prepared,
        pattern,
        FractureRequest(
            point,
            parse_vec3(direction, "--direction"),
            radius,
            scale,
            seed,
            opts,
        ),
    )
    glb = result.to_glb()
    t_frac = time.perf_counter() - t1
    tmp = output.with_name(output.name + ".tmp")
    tmp.write_bytes(glb)
    tmp.replace(output)
    summary = result.summary()
    summary["output"] = str(output)
    summary["bytes"] = len(glb)
    summary["mesh_volume"] = float(prepared.volume)
    summary["timings_ms"]["load_or_prepare"] = round(t_prep * 1e3, 3)
    summary["timings_ms"]["fracture_and_glb"] = round(t_frac * 1e3, 3)
    if as_json:
        from cleave.engine.collision.report import collision_report

        summary["collision_check"] = collision_report(result.fragments, float(prepared.volume))
        emit_json(summary)
    else:
        click.echo(
            f"{summary['fragments']} fragments, {summary['triangles']} triangles, "
            f"{t_frac * 1e3:.1f} ms → {output}"
        )


def _colour(value: str | None) -> tuple[float, ...] | None:
    """An ``r,g,b[,a]`` option value as numbers (range checked by the options)."""
    if value is None:
        return None
    try:
        parts = tuple(float(x) for x in value.split(","))
    except ValueError:
        raise click.BadParameter(
            f"expected r,g,b[,a] numbers, got {value!r}", param_hint="--interior-colour"
        ) from None
    if len(parts) not in (3, 4):
        raise click.BadParameter(
            f"expected three or four numbers, got {value!r}", param_hint="--interior-colour"
        )
    return parts
