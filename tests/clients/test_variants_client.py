"""Swap variants through the Python client against a real server: the bunny, K = 16."""

from __future__ import annotations

import asyncio
import math
from typing import Any

import pytest

from cleave_client import AsyncClient, Client, NotFoundError
from tests.clients.conftest import LiveServer
from tests.conftest import mesh_path


@pytest.fixture(scope="module")
def bunny_variants(live: LiveServer) -> tuple[str, dict[str, Any], list[float]]:
    seen: list[float] = []
    with Client(live.url, timeout=300) as client:
        mesh = client.upload_mesh(mesh_path("stanford-bunny.obj"), name="bunny")
        vset = client.build_variants(mesh["id"], "uniform-64", 16, seed=1, progress=seen.append)
    return str(mesh["id"]), vset, seen


def test_building_16_bunny_variants_reports_progress(
    bunny_variants: tuple[str, dict[str, Any], list[float]],
) -> None:
    mesh_id, vset, seen = bunny_variants
    assert vset["mesh_id"] == mesh_id
    assert vset["count"] == 16
    assert len({v["id"] for v in vset["variants"]}) == 16
    assert seen == sorted(seen)
    assert seen[-1] == 1.0


def test_swap_matches_brute_force_and_downloads_the_glb(
    live: LiveServer, bunny_variants: tuple[str, dict[str, Any], list[float]]
) -> None:
    mesh_id, vset, _ = bunny_variants
    sites = [v["site"] for v in vset["variants"]]
    with Client(live.url) as client:
        assert client.list_variants(mesh_id)["current"] == vset["id"]
        for point in ([0.0, 0.1, 0.0], sites[5], [1.0, 1.0, 1.0]):
            ans = client.swap(mesh_id, point, direction=(0.0, 0.0, 1.0))
            dists = [math.dist(s, point) for s in sites]
            best = min(range(16), key=lambda i: (dists[i], i))
            assert ans["index"] == best
            assert ans["distance"] == pytest.approx(dists[best], abs=1e-12)
            assert ans["set_id"] == vset["id"]
        glb = client.download_variant(ans["variant_id"])
        assert glb[:4] == b"glTF"
        assert len(glb) == vset["variants"][ans["index"]]["bytes"]
        with pytest.raises(NotFoundError, match="no variant set yet"):
            client.swap("sample", [0, 0, 0])


def test_async_client_swaps_too(
    live: LiveServer, bunny_variants: tuple[str, dict[str, Any], list[float]]
) -> None:
    mesh_id, vset, _ = bunny_variants

    async def go() -> dict[str, Any]:
        async with AsyncClient(live.url) as client:
            listing = await client.list_variants(mesh_id)
            assert listing["current"] == vset["id"]
            return await client.swap(mesh_id, vset["variants"][3]["site"])

    ans = asyncio.run(go())
    assert ans["index"] == 3
    assert ans["distance"] == 0.0
