"""The benchmark tooling: interleaving, spread, the fair baselines on a procedural mesh,
and docs/performance.md's tables being generated from the committed JSON."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cleave.api.sample import SAMPLE_FILENAME, sample_obj
from cleave.prep import prepare_mesh
from cleave_bench.fracture import Case, _rounds, run_case
from cleave_bench.patterns import peers as patterns_peers
from cleave_bench.patterns import run_case as run_patterns_case
from cleave_bench.stats import interleave, provenance, spread
from cleave_bench.table import fill, patterns_table, table
from cleave_patterns import build

REPO = Path(__file__).resolve().parents[2]


def test_interleave_rotates_the_order_and_passes_the_round() -> None:
    calls: list[tuple[str, int]] = []
    sides = {name: (lambda r, name=name: calls.append((name, r))) for name in "abc"}
    timed = interleave(sides, rounds=3, warmup=1)
    assert calls[:3] == [("a", -1), ("b", -1), ("c", -1)]
    assert [c[0] for c in calls[3:]] == list("abcbcacab")
    assert [c[1] for c in calls[3:]] == [0, 0, 0, 1, 1, 1, 2, 2, 2]
    assert all(len(v) == 3 for v in timed.values())


def test_spread_reports_median_quartiles_and_samples() -> None:
    s = spread([5.0, 1.0, 3.0, 2.0, 4.0])
    assert (s["median_ms"], s["min_ms"], s["max_ms"]) == (3.0, 1.0, 5.0)
    assert (s["p25_ms"], s["p75_ms"]) == (2.0, 4.0)
    assert s["samples_ms"] == [5.0, 1.0, 3.0, 2.0, 4.0]


def test_provenance_names_the_commit_machine_and_libraries() -> None:
    p = provenance()
    assert p["commit"] and p["cpu"] and p["cores"] >= 1 and p["date"].endswith("+00:00")
    assert {"numpy", "numba", "manifold3d"} <= set(p["libraries"])


@pytest.mark.parametrize("local", [False, True])
def test_every_side_runs_on_a_procedural_mesh(local: bool) -> None:
    """Full and local: 5 interleaved rounds per side, the culled naive baseline and the
    manifold3d pipeline on the same cells, no fallback, a ratio per baseline."""
    mesh = prepare_mesh(sample_obj(), SAMPLE_FILENAME)
    pattern = build("uniform-64")
    case = Case("rock", mesh, pattern, local, _rounds(mesh, pattern, 6, local))
    out = run_case(case, with_manifold=True)
    assert out["rounds"] == 5
    assert set(out["sides"]) == {"cleave", "naive_culled", "manifold_pipeline"}
    assert all(len(s["samples_ms"]) == 5 for s in out["sides"].values())
    assert out["fallbacks"] == [] and out["fragments"] >= 2
    assert out["ratio_vs_naive_culled"] > 0 and out["ratio_vs_manifold_pipeline"] > 0
    assert {"cut", "shapes"} <= set(out["stages_ms"]) and out["glb_bytes"] > 0
    if local:
        assert all(r is not None and r > 0 for r in out["radius"])


def test_performance_page_tables_are_generated_from_the_committed_json() -> None:
    page = (REPO / "docs" / "performance.md").read_text()
    for path in sorted((REPO / "docs" / "bench").glob("*.json")):
        report = json.loads(path.read_text())
        assert fill(page, report["benchmark"], table(report)) == page, (
            f"docs/performance.md is stale for {path.name}: run "
            f"`cleave-bench table {path.relative_to(REPO)} --doc docs/performance.md`"
        )
        for case in report["cases"]:
            if report["benchmark"] in ("fracture", "patterns"):
                assert all(len(s["samples_ms"]) >= 5 for s in case["sides"].values())
            else:  # swap: both routes in every round
                assert len(set(map(len, case["rps_samples"].values()))) == 1


def test_patterns_bench_runs_every_side_on_the_same_sites() -> None:
    """5 interleaved rounds per side; voro++'s sides when installed; volumes agree."""
    out = run_patterns_case(64, rounds=5, seed=3)
    voropp = patterns_peers()["voropp"]
    expected = {"cleave", "cleave_1_thread", "scipy"}
    expected |= {"voropp_library"} if voropp["library_bench"] else set()
    expected |= {"voropp_cli"} if voropp["cli"] else set()
    assert set(out["sides"]) == expected
    assert all(len(s["samples_ms"]) == 5 for s in out["sides"].values())
    assert out["checks"]["cleave_volume"] == pytest.approx(8.0)
    if voropp["library_bench"]:
        assert out["checks"]["voropp_volume"] == pytest.approx(8.0)
        assert out["checks"]["voropp_cells"] == 64 and out["ratios"]["vs_voropp_library"] > 0
    report = {"provenance": provenance(), "peers": patterns_peers(), "cases": [out]}
    report["goal"] = {"ratio_vs_voropp_library": 1.0}
    assert len(patterns_table(report).splitlines()) == 5


def test_fill_replaces_only_the_named_block() -> None:
    doc = "a\n<!-- bench:x -->\nold\n<!-- /bench:x -->\nb\n"
    assert fill(doc, "x", "new") == "a\n<!-- bench:x -->\nnew\n<!-- /bench:x -->\nb\n"
    with pytest.raises(ValueError, match="bench:y"):
        fill(doc, "y", "new")


def test_service_load_reports_percentiles_statuses_and_rss(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A few clients for ~2 s against a real ``cleave serve`` with one worker and one
    queue place: fractures with fresh seeds (some refused with 503 and Retry-After) and
    reads of stored results, every answer 2xx or 503 with Retry-After."""
    import httpx

    from cleave_bench.server import served
    from cleave_bench.service import load

    def body(seed: int) -> dict[str, object]:
        return {"pattern": "uniform-64", "impact": [0.0, 0.0, 0.7], "seed": seed}

    url = "/v1/meshes/sample/fracture"
    monkeypatch.setenv("CLEAVE_WORKERS", "1")  # read by the server process
    monkeypatch.setenv("CLEAVE_QUEUE_SIZE", "1")
    with served(tmp_path / "store", 300) as server:
        first = httpx.post(server.url + url, json=body(0), timeout=120)
        assert first.status_code == 200
        out = load(server.url, server.pid, url, body, [first.headers["cleave-result"]], 6, 2.0)
    assert out["violations"] == [] and out["clients"] == 6 and out["seconds"] >= 2.0
    assert out["routes"]["fracture"]["statuses"].get("503", 0) >= 1  # and honoured
    assert set(out["routes"]) == {"fracture", "result", "result_glb"}
    for route in out["routes"].values():
        assert route["ok"] >= 1 and set(route["statuses"]) <= {"200", "503"}
        p = route["latency_ms"]
        assert 0 < p["p50"] <= p["p90"] <= p["p99"] <= p["max"]
    assert out["ok_per_s"] > 0
    rss = out["server_rss_mb"]
    assert rss["start"] > 50 and rss["end"] > 50 and rss["max"] >= rss["end"]
