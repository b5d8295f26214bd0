"""Markdown tables from a benchmark's JSON (``cleave-bench table``), and the block of
``docs/performance.md`` they fill (between ``<!-- bench:NAME -->`` markers)."""

from __future__ import annotations

import re
from typing import Any


def _ms(side: dict[str, Any]) -> str:
    return f"{side['median_ms']:.1f} ({side['p25_ms']:.1f}–{side['p75_ms']:.1f})"


def fracture_table(report: dict[str, Any]) -> str:
    """One row per case: medians with quartiles per side, ratios, stages, bytes (the
    compact GLB's column only when the report has its figures)."""
    compact = any("compact_glb_bytes" in c for c in report["cases"])
    rows = [
        "| case | mesh tris | cells | fragments | Cleave ms | naive culled ms | "
        "manifold pipeline ms | × naive | × manifold | shapes ms | GLB KB | "
        + ("compact KB | " if compact else "")
        + "first ms |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
        + ("---:|" if compact else "")
        + "---:|",
    ]
    for c in report["cases"]:
        sides = c["sides"]
        man = sides.get("manifold_pipeline")
        compact_kb = f"{_compact_kb(c)} | " if compact else ""
        rows.append(
            f"| {c['case']} | {c['mesh_triangles']:,} | {c['cells']} | {c['fragments']:g} | "
            f"{_ms(sides['cleave'])} | {_ms(sides['naive_culled'])} | "
            f"{_ms(man) if man else '—'} | {c['ratio_vs_naive_culled']:.1f}× | "
            f"{str(c['ratio_vs_manifold_pipeline']) + '×' if man else '—'} | "
            f"{c['stages_ms'].get('shapes', 0):.1f} | {c['glb_bytes'] / 1024:.0f} | "
            f"{compact_kb}{c['first_fracture']['median_ms']:.0f} |"
        )
    p = report["provenance"]
    rows.append("")
    rows.append(
        f"{p['date']}, commit `{p['commit'][:12]}`, {p['cpu']} ({p['cores']} cores), "
        f"{report['engine_threads']} engine thread(s), {report['cases'][0]['rounds']} "
        "interleaved rounds per side after a warm-up round; median (quartiles)."
    )
    return "\n".join(rows)


def _compact_kb(case: dict[str, Any]) -> str:
    """The compact GLB's KB and its share of the standard GLB's, or a dash."""
    if "compact_glb_bytes" not in case:
        return "—"
    size = case["compact_glb_bytes"]
    return f"{size / 1024:.0f} ({size / case['glb_bytes']:.0%})"


def swap_table(report: dict[str, Any]) -> str:
    """One row per case: p50/p99 on one connection, requests/s at N connections, ratio."""
    rows = [
        "| case | healthz p50 ms | swap p50 ms | swap p99 ms | healthz req/s | swap req/s | "
        "swap / healthz |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for c in report["cases"]:
        rows.append(
            f"| {c['case']} | {c['healthz_p50_ms']:.3f} | {c['swap_p50_ms']:.3f} | "
            f"{c['swap_p99_ms']:.3f} | {c['healthz_rps']:,} | {c['swap_rps']:,} | "
            f"{c['ratio']:.2f}× |"
        )
    p = report["provenance"]
    rows.append("")
    rows.append(
        f"{p['date']}, commit `{p['commit'][:12]}`, {p['cpu']} ({p['cores']} cores); "
        f"{report['connections']} connections, {report['rounds']} alternating rounds of "
        f"{report['seconds_per_round']:g} s per route (median); latency: "
        f"{report['one_connection_requests']} requests per route on one connection, taking turns. "
        f"Goal: ≥ {report['goal']['ratio']}× and p50 ≤ {report['goal']['swap_p50_ms']} ms."
    )
    return "\n".join(rows)


def _side_ms(sides: dict[str, Any], name: str) -> str:
    return _ms(sides[name]) if name in sides else "—"


def _ratio(ratios: dict[str, Any], name: str) -> str:
    return f"{ratios[name]:.2f}×" if name in ratios else "—"


def patterns_table(report: dict[str, Any]) -> str:
    """One row per cell count: medians with quartiles per side, cells/s, ratios."""
    rows = [
        "| cells | Cleave ms | Cleave 1 thread ms | voro++ library ms | voro++ CLI ms | "
        "scipy ms | Cleave cells/s | voro++ cells/s | × voro++ | × voro++ (1 thread) | "
        "× voro++ CLI |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for c in report["cases"]:
        sides, ratios, rate = c["sides"], c["ratios"], c["cells_per_s"]
        rows.append(
            f"| {c['cells']:,} | {_ms(sides['cleave'])} | {_ms(sides['cleave_1_thread'])} | "
            f"{_side_ms(sides, 'voropp_library')} | {_side_ms(sides, 'voropp_cli')} | "
            f"{_side_ms(sides, 'scipy')} | {rate['cleave']:,} | "
            f"{format(rate['voropp_library'], ',') if 'voropp_library' in rate else '—'} | "
            f"{_ratio(ratios, 'vs_voropp_library')} | "
            f"{_ratio(ratios, '1_thread_vs_voropp_library')} | "
            f"{_ratio(ratios, 'vs_voropp_cli')} |"
        )
    p, peer = report["provenance"], report["peers"]["voropp"]
    rows.append("")
    rows.append(
        f"{p['date']}, commit `{p['commit'][:12]}`, {p['cpu']} ({p['cores']} cores), "
        f"voro++ {peer['package_version'] or 'not installed'} (one thread); "
        f"{report['cases'][0]['rounds']} interleaved rounds per side after a warm-up "
        "round, fresh sites every round; median (quartiles). × is the baseline's time over "
        f"Cleave's (> 1: Cleave is faster); goal ≥ {report['goal']['ratio_vs_voropp_library']}× "
        "voro++'s library on the machine's cores."
    )
    return "\n".join(rows)


TABLES = {"fracture": fracture_table, "swap": swap_table, "patterns": patterns_table}


def table(report: dict[str, Any]) -> str:
    """The table for ``report`` (by its ``benchmark`` field)."""
    return TABLES[report["benchmark"]](report)


def fill(doc: str, name: str, body: str) -> str:
    """``doc`` with the block between ``<!-- bench:name -->`` and ``<!-- /bench:name -->``
    replaced by ``body``."""
    pat = re.compile(rf"(<!-- bench:{name} -->\n).*?(<!-- /bench:{name} -->)", re.S)
    if not pat.search(doc):
        raise ValueError(f"no <!-- bench:{name} --> block")
    return pat.sub(lambda m: m.group(1) + body.rstrip("\n") + "\n" + m.group(2), doc)
