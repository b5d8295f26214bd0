"""``cleave mesh …``: diagnose and prepare meshes for fracture.

Errors raise :class:`~cleave.errors.MeshError`; the top-level ``cleave`` command prints
them as one line on stderr and exits 1.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from cleave.cli._base import emit_json, option_with_default
from cleave.prep import (
    DecomposeParams,
    Limits,
    PrepareParams,
    inspect_mesh,
    prepare_mesh,
    prepared_summary,
    write_artifact,
)
from cleave.prep.limits import DEFAULT_MAX_FILE_BYTES, DEFAULT_MAX_TRIANGLES
from cleave.prep.resources import FolderResources
from cleave_patterns.progress import progress_bar


def _read(path: str, limits: Limits) -> bytes:
    p = Path(path)
    limits.check_file_size(p.stat().st_size)
    return p.read_bytes()


def _limit_options(func: Any) -> Any:
    func = option_with_default(
        "--max-triangles",
        click.IntRange(1),
        DEFAULT_MAX_TRIANGLES,
        "refuse meshes with more triangles",
    )(func)
    return option_with_default(
        "--max-bytes", click.IntRange(1), DEFAULT_MAX_FILE_BYTES, "refuse files larger than this"
    )(func)


@click.group()
def mesh() -> None:
    """Diagnose and prepare meshes (OBJ, glTF/GLB, STL, PLY) for fracture."""


@mesh.command("info")
@click.argument("file", type=click.Path(exists=True, dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="print the full report as JSON")
@_limit_options
def info(file: str, as_json: bool, max_bytes: int, max_triangles: int) -> None:
    """Diagnose FILE (a raw mesh or a prepared .cmesh) and say what preparation will do."""
    limits = Limits(max_file_bytes=max_bytes, max_triangles=max_triangles)
    report = inspect_mesh(_read(file, limits), Path(file).name, limits)
    if as_json:
        emit_json(report)
        return
    if report["kind"] == "prepared":
        _print_prepared(report)
        return
    lo, hi = report["bounds"]
    lines = [
        f"format        {report['format']}",
        f"vertices      {report['vertices']} (file: {report['file_vertices']})",
        f"triangles     {report['triangles']}",
        f"bounds        {_vec(lo)} .. {_vec(hi)}",
        f"bodies        {report['bodies']} ({report['sheets']} sheets; "
        f"{report['file_parts']} parts in the file)",
        f"boundary      {report['boundary_edges']} edges in {report['boundary_loops']} loops",
        f"non-manifold  {report['non_manifold_edges']} edges",
        f"degenerate    {report['degenerate_triangles']} triangles",
        f"winding       {'consistent' if report['winding_consistent'] else 'inconsistent'}",
        f"crossings     {_crossings(report['self_intersections'])}",
        f"closed        {'yes' if report['closed'] else 'no'}",
    ]
    if report["volume"] is not None:
        lines.append(f"volume        {report['volume']:.6g}")
    if report["preparable"]:
        lines.append("preparation:  " + "; ".join(report["plan"]))
    else:
        lines.append(f"preparation:  refused: {report['refusal']}")
    click.echo("\n".join(lines))


def _crossings(block: dict[str, Any]) -> str:
    if not block["checked"]:
        return "not checked (too many candidate pairs)"
    return f"{block['crossing_triangle_pairs']} triangle pairs"


def _vec(v: list[float]) -> str:
    return "(" + ", ".join(f"{x:.6g}" for x in v) + ")"


def _print_prepared(report: dict[str, Any]) -> None:
    d = report["decomposition"]
    lines = [
        f"id            {report['id']}",
        f"triangles     {report['triangles']} ({report['generated_triangles']} generated)",
        f"volume        {report['volume']:.6g}",
        f"repairs       {'; '.join(report['repairs']) or 'none'}",
        f"hulls         {d.get('pieces')} (max {d.get('max_piece_vertices')} vertices)",
        f"coverage      {100 * d.get('coverage', 0):.3f} %",
        f"excess        {100 * d.get('excess', 0):.2f} %",
    ]
    click.echo("\n".join(lines))


@mesh.command("prepare")
@click.argument("file", type=click.Path(exists=True, dir_okay=False))
@click.option("-o", "--output", "out", type=click.Path(dir_okay=False), help="artifact path")
@click.option("--json", "as_json", is_flag=True, help="print the summary as JSON")
@option_with_default("--max-vertices", click.IntRange(4, 255), 64, "vertex budget per convex hull")
@option_with_default(
    "--tolerance",
    click.FloatRange(0, 10, min_open=True),
    DecomposeParams().tolerance,
    "accepted hull excess per convex piece (relative)",
)
@option_with_default(
    "--max-pieces", click.IntRange(1, 4096), DecomposeParams().max_pieces, "most convex pieces"
)
@option_with_default(
    "--merge-tolerance",
    click.FloatRange(0, 1),
    DecomposeParams().merge_tolerance,
    "merge neighbouring hulls while a merge adds at most this fraction of the volume",
)
@_limit_options
def prepare(
    file: str,
    out: str | None,
    as_json: bool,
    max_vertices: int,
    tolerance: float,
    max_pieces: int,
    merge_tolerance: float,
    max_bytes: int,
    max_triangles: int,
) -> None:
    """Import, repair and convex-decompose FILE; write the artifact to OUT.

    OUT defaults to FILE's name with the extension .cmesh, in the current directory.
    Material libraries, textures and glTF buffers are read from FILE's folder.
    """
    limits = Limits(max_file_bytes=max_bytes, max_triangles=max_triangles)
    params = PrepareParams(
        decomposition=DecomposeParams(
            max_vertices=max_vertices,
            tolerance=tolerance,
            max_pieces=max_pieces,
            merge_tolerance=merge_tolerance,
        ),
        limits=limits,
    )
    data = _read(file, limits)
    with progress_bar(f"preparing {Path(file).name}") as bar:
        resources = FolderResources(Path(file).parent, limits)
        prepared = prepare_mesh(data, Path(file).name, params, bar, resources)
    target = Path(out) if out else Path(Path(file).stem + ".cmesh")
    write_artifact(prepared, target)
    if as_json:
        summary = prepared_summary(prepared)
        summary["output"] = str(target)
        emit_json(summary)
    else:
        d = prepared.decomposition
        click.echo(
            f"{prepared.id}  {target}  {prepared.surface.triangle_count} triangles, "
            f"{d['pieces']} hulls, coverage {100 * d['coverage']:.3f} %, "
            f"excess {100 * d['excess']:.2f} %"
        )
