"""``cleave pattern …``: author, inspect, export and preview fracture patterns.

Errors raise :class:`~cleave_patterns.errors.PatternError`; the top-level ``cleave``
command turns them into one line on stderr and a non-zero exit.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import click
import numpy as np

from cleave_geometry.atomic import write_atomic
from cleave_patterns import format as fmt
from cleave_patterns.errors import PatternError
from cleave_patterns.export import cells_json, summary
from cleave_patterns.library import BUILTINS, build_all
from cleave_patterns.params import KIND_HELP, KINDS, PARAMS, ParamSpec
from cleave_patterns.pattern import PatternSpec, generate
from cleave_patterns.progress import progress_bar
from cleave_patterns.region import REGION_KINDS

F = TypeVar("F", bound=Callable[..., Any])


def _print_json(data: Any) -> None:
    click.echo(json.dumps(data, indent=2, sort_keys=True, allow_nan=False))


@click.group()
def pattern() -> None:
    """Author and inspect Voronoi fracture patterns.

    Pattern frame: origin = impact point, +z = impact direction (into the object).
    """


def _kind_options() -> list[ParamSpec]:
    seen: dict[str, ParamSpec] = {}
    for specs in PARAMS.values():
        for spec in specs:
            seen.setdefault(spec.name, spec)
    return list(seen.values())


def _option_help(name: str) -> str:
    kinds = [k for k, specs in PARAMS.items() if any(s.name == name for s in specs)]
    parts = []
    for k in kinds:
        spec = next(s for s in PARAMS[k] if s.name == name)
        default = "derived" if spec.default is None else json.dumps(spec.default)
        parts.append(f"[{k}] {spec.help} (default {default})")
    return "; ".join(parts)


def _with_kind_options(func: Any) -> Any:
    for spec in reversed(_kind_options()):
        flag = "--" + spec.name.replace("_", "-")
        if spec.type == "bool":
            func = click.option(
                f"{flag}/--no-{flag[2:]}", spec.name, default=None, help=_option_help(spec.name)
            )(func)
        elif spec.type == "points":
            func = click.option(
                flag,
                spec.name,
                metavar="FILE",
                default=None,
                help="[points] file of sites: JSON [[x,y,z],…], .npy, or text with 3 columns",
            )(func)
        else:
            metavar = "X,Y,Z" if spec.type in ("vec3", "ivec3") else spec.type.upper()
            func = click.option(
                flag, spec.name, metavar=metavar, default=None, help=_option_help(spec.name)
            )(func)
    return func


def _output_option(text: str) -> Callable[[F], F]:
    """The required ``-o/--output`` option: the file to write, described by ``text``."""
    return click.option(
        "-o", "--output", "output", required=True, type=click.Path(dir_okay=False), help=text
    )


@pattern.command("new")
@click.option(
    "--kind", "kind", required=True, metavar="KIND", help="generator: " + ", ".join(KINDS)
)
@click.option(
    "--cells",
    "cells",
    metavar="N",
    default=None,
    help="number of cells, 1-100000 (for points: optional, = their count)",
)
@click.option(
    "--seed", "seed", metavar="S", default="0", show_default=True, help="random seed, 0 … 2**63-1"
)
@click.option(
    "--region",
    "region",
    metavar="REGION",
    default="cube",
    show_default=True,
    help="pattern space: " + ", ".join(REGION_KINDS),
)
@_with_kind_options
@_output_option("pattern file to write (.cpat)")
@click.option("--json", "as_json", is_flag=True, help="print the pattern's summary as JSON")
def new(
    kind: str,
    cells: str | None,
    seed: str,
    region: str,
    output: str,
    as_json: bool,
    **params: Any,
) -> None:
    """Generate a pattern and write it; prints its ID.

    \b
    Kinds:
    """
    given = {k: v for k, v in params.items() if v is not None}
    if kind == "points" and "points" in given:
        given["points"] = read_points(Path(given["points"]))
    if kind not in KINDS:
        raise PatternError(f"unknown pattern kind {kind!r}; expected one of {', '.join(KINDS)}")
    for name in list(given):
        if not any(s.name == name for s in PARAMS[kind]):
            flag = "--" + name.replace("_", "-")
            raise PatternError(f"option {flag} does not apply to kind {kind!r}")
    if kind == "points" and "points" not in given:
        raise PatternError("kind 'points' needs --points FILE")
    spec = PatternSpec.create(
        kind,
        None if cells is None else _int_text("cells", cells),
        _int_text("seed", seed),
        region,
        **given,
    )
    with progress_bar(f"{kind} × {spec.cells} cells") as report:
        pat = generate(spec, report)
    data = fmt.to_bytes(pat)
    out = Path(output)
    if not out.parent.exists():
        raise PatternError(f"{out.parent}: no such directory")
    write_atomic(out, data)
    if as_json:
        _print_json(summary(pat, len(data)))
    else:
        click.echo(pat.id)


new.help = (new.help or "") + "\n".join(f"  {k:<12} {KIND_HELP[k]}" for k in KINDS)


def _int_text(name: str, text: str) -> int:
    try:
        return int(text.strip())
    except ValueError:
        raise PatternError(f"{name} must be an integer, got {text!r}") from None


def read_points(path: Path) -> list[list[float]]:
    """Sites from a JSON, ``.npy`` or whitespace/comma text file (one ``x y z`` a line)."""
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise PatternError(f"{path}: cannot read points ({exc.strerror or exc})") from None
    try:
        if path.suffix == ".npy":
            import io

            arr = np.load(io.BytesIO(raw), allow_pickle=False)
        elif raw.lstrip()[:1] in (b"[", b"{"):
            data = json.loads(raw)
            if isinstance(data, dict):
                data = data.get("points", data.get("sites"))
            arr = np.asarray(data, dtype=np.float64)
        else:
            rows = []
            for line in raw.decode("utf-8").splitlines():
                line = line.split("#", 1)[0].replace(",", " ").strip()
                if line:
                    rows.append([float(v) for v in line.split()])
            arr = np.asarray(rows, dtype=np.float64)
    except (ValueError, TypeError, UnicodeDecodeError, OSError) as exc:
        raise PatternError(f"{path}: cannot parse points: {exc}") from None
    if arr.ndim != 2 or arr.shape[1] != 3 or len(arr) == 0:
        raise PatternError(f"{path}: points must be rows of x y z, got shape {arr.shape}")
    return [[float(v) for v in row] for row in arr.tolist()]


@pattern.command("info")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="print JSON")
def info(file: str, as_json: bool) -> None:
    """Show a pattern file's ID, kind, cells, region, volume, seed and parameters."""
    pat = fmt.load(file)
    data = summary(pat, Path(file).stat().st_size)
    if as_json:
        _print_json(data)
        return
    vol = data["cell_volume"]
    lines = [
        f"id            {data['id']}",
        f"kind          {data['kind']}",
        f"cells         {data['cells']}",
        f"region        {data['region']['kind']} (half-size {data['region']['half_size']:g})",
        f"volume_total  {data['volume_total']:.12g} (region {data['region_volume']:.12g})",
        f"seed          {data['seed']}",
        f"params        {json.dumps(data['params'])}"
        if data["kind"] != "points"
        else f"params        {len(data['params']['points'])} user points",
        f"faces         {data['faces']}",
        f"bonds         {data['bonds']}",
        f"cell volume   min {vol['min']:.4g}  mean {vol['mean']:.4g}  max {vol['max']:.4g}",
        f"format        v{data['format_version']}, generator v{data['generator_version']}, "
        f"{data['bytes']} bytes",
    ]
    click.echo("\n".join(lines))


@pattern.command("export")
@click.argument("file", type=click.Path(dir_okay=False))
@_output_option("JSON file to write ('-' for stdout)")
def export(file: str, output: str) -> None:
    """Write every cell as JSON: {"cells": [{"site", "vertices", "faces", "neighbors"}, …]}."""
    pat = fmt.load(file)
    text = json.dumps(cells_json(pat), separators=(",", ":"), allow_nan=False)
    if output == "-":
        sys.stdout.write(text + "\n")
    else:
        write_atomic(Path(output), text.encode())


@pattern.command("preview")
@click.argument("file", type=click.Path(dir_okay=False))
@_output_option("PNG file to write")
@click.option(
    "--size",
    default=900,
    show_default=True,
    type=click.IntRange(200, 4000),
    help="height of the picture in pixels",
)
def preview(file: str, output: str, size: int) -> None:
    """Render an exploded, coloured view of the cells and a slice through the impact."""
    from cleave_patterns.preview import render_png

    pat = fmt.load(file)
    write_atomic(Path(output), render_png(pat, size))


@pattern.command("library")
@click.option("--json", "as_json", is_flag=True, help="print JSON")
@click.option(
    "--write",
    "write_dir",
    type=click.Path(file_okay=False),
    default=None,
    help="also write every built-in pattern into this folder as NAME.cpat",
)
def library(as_json: bool, write_dir: str | None) -> None:
    """List the built-in patterns (generated deterministically by this code)."""
    with progress_bar("building library") as report:
        entries = build_all(report)
    rows = []
    for entry, pat in entries:
        rows.append(
            {
                "name": entry.name,
                "id": pat.id,
                "kind": entry.kind,
                "cells": pat.count,
                "description": entry.description,
            }
        )
        if write_dir is not None:
            folder = Path(write_dir)
            folder.mkdir(parents=True, exist_ok=True)
            fmt.save(pat, folder / f"{entry.name}.cpat")
    if as_json:
        _print_json({"patterns": rows})
        return
    for row in rows:
        click.echo(
            f"{row['name']:<14} {row['id']}  {row['kind']:<12} {row['cells']:>5}  "
            f"{row['description']}"
        )


__all__ = ["BUILTINS", "pattern"]
