"""Swap variants: sites spread over the surface, builds, and the nearest-site lookup."""

from __future__ import annotations

import io
import json
import math
import struct
from pathlib import Path

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner

from cleave.cli import cli
from cleave.errors import FractureError
from cleave.prep import prepare_mesh
from cleave.prep.model import PreparedMesh
from cleave.variants import VariantIndex, build_variants, read_manifest, surface_sites
from cleave_patterns import build
from tests.conftest import mesh_path


@pytest.fixture(scope="module")
def spot() -> PreparedMesh:
    path = mesh_path("spot.obj")
    return prepare_mesh(path.read_bytes(), path.name)


def _trimesh(prepared: PreparedMesh) -> trimesh.Trimesh:
    s = prepared.surface
    return trimesh.Trimesh(s.positions, s.triangles, process=False)


def _winding_numbers(prepared: PreparedMesh, points: np.ndarray) -> np.ndarray:
    """Generalised winding number of each point (1 inside a closed mesh, 0 outside)."""
    c = prepared.surface.positions[prepared.surface.triangles]
    out = []
    for p in points:
        a, b, d = c[:, 0] - p, c[:, 1] - p, c[:, 2] - p
        la, lb, ld = (np.linalg.norm(x, axis=1) for x in (a, b, d))
        num = np.einsum("ij,ij->i", a, np.cross(b, d))
        den = (
            la * lb * ld
            + np.einsum("ij,ij->i", a, b) * ld
            + np.einsum("ij,ij->i", b, d) * la
            + np.einsum("ij,ij->i", d, a) * lb
        )
        out.append(np.sum(2.0 * np.arctan2(num, den)) / (4.0 * np.pi))
    return np.array(out)


def _on_some_triangle(prepared: PreparedMesh, p: np.ndarray, tol: float) -> bool:
    c = prepared.surface.positions[prepared.surface.triangles]
    e1, e2 = c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]
    n = np.cross(e1, e2)
    n2 = np.einsum("ij,ij->i", n, n)
    w = p - c[:, 0]
    plane = np.abs(np.einsum("ij,ij->i", w, n)) / np.sqrt(n2)
    u = np.einsum("ij,ij->i", np.cross(w, e2), n) / n2
    v = np.einsum("ij,ij->i", np.cross(e1, w), n) / n2
    ok = (plane < tol) & (u >= -1e-9) & (v >= -1e-9) & (u + v <= 1 + 1e-9)
    return bool(np.any(ok))


def test_sites_lie_on_the_surface_with_inward_normals(spot: PreparedMesh) -> None:
    sites, normals = surface_sites(spot.surface, 24, seed=3)
    size = float(np.linalg.norm(spot.bounds[1] - spot.bounds[0]))
    assert all(_on_some_triangle(spot, p, 1e-9 * size) for p in sites)
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0)
    step = 1e-3 * size
    assert np.allclose(_winding_numbers(spot, sites + step * normals), 1.0, atol=1e-6)
    assert np.allclose(_winding_numbers(spot, sites - step * normals), 0.0, atol=1e-6)


def test_sites_are_spread_farther_than_random_samples(spot: PreparedMesh) -> None:
    sites, _ = surface_sites(spot.surface, 16, seed=1)
    rand, _ = trimesh.sample.sample_surface(_trimesh(spot), 16, seed=1)  # no spreading

    def min_gap(p: np.ndarray) -> float:
        d = np.linalg.norm(p[:, None] - p[None], axis=2) + np.eye(len(p)) * 1e9
        return float(d.min())

    assert min_gap(sites) > 2.0 * min_gap(np.asarray(rand))


def test_sites_are_deterministic_for_a_seed(spot: PreparedMesh) -> None:
    a = surface_sites(spot.surface, 8, seed=5)
    b = surface_sites(spot.surface, 8, seed=5)
    c = surface_sites(spot.surface, 8, seed=6)
    assert np.array_equal(a[0], b[0])
    assert np.array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0])


@pytest.mark.parametrize("count", [0, 257])
def test_variant_counts_outside_1_to_256_are_refused(spot: PreparedMesh, count: int) -> None:
    with pytest.raises(FractureError, match="between 1 and 256"):
        build_variants(spot, build("uniform-64"), count)


def test_building_twice_gives_the_same_ids(spot: PreparedMesh) -> None:
    a = build_variants(spot, build("uniform-64"), 2, seed=4)
    b = build_variants(spot, build("uniform-64"), 2, seed=4)
    assert a.id == b.id
    assert [v.id for v in a.variants] == [v.id for v in b.variants]
    assert [v.glb for v in a.variants] == [v.glb for v in b.variants]


def _brute_force(sites: list[list[float]], point: list[float]) -> tuple[int, float]:
    best, best_d = -1, math.inf
    for i, s in enumerate(sites):
        d = math.dist(s, point)
        if d < best_d:
            best, best_d = i, d
    return best, best_d


def test_pick_equals_a_brute_force_nearest_site_check() -> None:
    rng = np.random.default_rng(0)
    sites = rng.normal(size=(40, 3))
    normals = rng.normal(size=(40, 3))
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    index = VariantIndex(sites, normals, [f"var_{i:032x}" for i in range(40)])
    points = np.vstack(
        [sites + rng.normal(scale=1e-3, size=sites.shape), rng.normal(scale=50.0, size=(60, 3))]
    )
    for p in points:
        ans = index.pick(p)
        k, d = _brute_force(sites.tolist(), p.tolist())
        assert ans.index == k
        assert ans.variant_id == f"var_{k:032x}"
        assert ans.distance == pytest.approx(d, rel=1e-12)


def test_pick_transform_maps_the_variant_frame_onto_the_reported_one() -> None:
    sites = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    normals = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    index = VariantIndex(sites, normals, ["var_a", "var_b"])
    point = np.array([0.9, 0.2, 0.1])
    for direction in ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.3, -0.2, 0.9]):
        ans = index.pick(point, direction)
        m = np.array(ans.transform)
        assert np.allclose(m[:3, :3] @ sites[1] + m[:3, 3], point)
        want = np.array(direction) / np.linalg.norm(direction)
        assert np.allclose(m[:3, :3] @ normals[1], want)
        assert np.allclose(m[:3, :3].T @ m[:3, :3], np.eye(3))
    with pytest.raises(FractureError, match="finite"):
        index.pick([np.nan, 0, 0])


def test_pick_rotation_for_every_direction_including_opposite_and_huge() -> None:
    """The rotation (plain floats) takes the variant's normal onto the direction and is
    orthonormal with determinant 1: random normals and directions, the opposite of the
    normal (also along x, where the half turn needs its other axis), a direction of
    1e200 (no overflow); the zero direction is refused."""
    rng = np.random.default_rng(7)
    normals = rng.normal(size=(40, 3))
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    normals[0] = [1.0, 0.0, 0.0]
    normals[1] = [0.0, 0.0, -1.0]
    for normal in normals:
        index = VariantIndex(np.zeros((1, 3)), normal[None], ["var_a"])
        for direction in (*rng.normal(size=(5, 3)), -normal, -normal * 1e200, normal):
            r = np.array(index.pick([0.1, 0.2, 0.3], direction).transform)[:3, :3]
            scaled = direction / np.abs(direction).max()  # no overflow in the norm
            want = scaled / np.linalg.norm(scaled)
            assert np.allclose(r @ normal, want, atol=1e-12)
            assert np.allclose(r.T @ r, np.eye(3), atol=1e-12)
            assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-12)
    with pytest.raises(FractureError, match="zero vector"):
        index.pick([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])


@pytest.mark.slow  # 16 fractures
def test_cli_builds_16_variants_of_spot_and_picks_like_the_library(tmp_path: Path) -> None:
    out = tmp_path / "spot-variants"
    res = CliRunner().invoke(
        cli,
        [
            "variants",
            "build",
            str(mesh_path("spot.obj")),
            "--pattern",
            "uniform-64",
            "--count",
            "16",
            "--seed",
            "2",
            "-o",
            str(out),
            "--json",
        ],
    )
    assert res.exit_code == 0, res.stderr
    manifest = json.loads(res.stdout)
    assert manifest == read_manifest(out) | {"variants": manifest["variants"]}
    assert manifest["count"] == 16
    assert len({v["id"] for v in manifest["variants"]}) == 16
    for row in manifest["variants"]:
        data = (out / row["file"]).read_bytes()
        assert len(data) == row["bytes"]
        scene = trimesh.load(io.BytesIO(data), file_type="glb")
        assert len(scene.geometry) >= row["fragments"] > 1
        (json_len,) = struct.unpack_from("<I", data, 12)
        gltf = json.loads(data[20 : 20 + json_len])
        fragment_nodes = [n for n in gltf["nodes"] if "mesh" in n]
        assert len(fragment_nodes) == row["fragments"]
    index = VariantIndex.from_manifest(manifest)
    for point in ([0.2, 0.3, 0.1], [10.0, -4.0, 2.0]):
        res = CliRunner().invoke(
            cli, ["variants", "pick", str(out), "--impact", ",".join(map(str, point)), "--json"]
        )
        assert res.exit_code == 0, res.stderr
        answer = json.loads(res.stdout)
        assert answer["variant_id"] == index.pick(point).variant_id
        k, d = _brute_force([v["site"] for v in manifest["variants"]], point)
        assert answer["index"] == k
        assert answer["distance"] == pytest.approx(d)


def test_cli_errors_are_one_line(tmp_path: Path) -> None:
    res = CliRunner().invoke(cli, ["variants", "pick", str(tmp_path), "--impact", "0,0,0"])
    assert res.exit_code == 1
    assert res.stderr.count("\n") == 1
    assert "not a variant folder" in res.stderr
    res = CliRunner().invoke(
        cli,
        [
            "variants",
            "build",
            str(mesh_path("spot.obj")),
            "-p",
            "uniform-64",
            "--count",
            "0",
            "-o",
            str(tmp_path / "x"),
        ],
    )
    assert res.exit_code == 2
    assert res.stderr.count("\n") == 1


@pytest.mark.slow  # 16 fractures of the full bunny
def test_cli_builds_16_variants_of_the_bunny(tmp_path: Path) -> None:
    out = tmp_path / "bunny-variants"
    res = CliRunner().invoke(
        cli,
        [
            "variants",
            "build",
            str(mesh_path("stanford-bunny.obj")),
            "--pattern",
            "uniform-64",
            "--count",
            "16",
            "-o",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.stderr
    manifest = read_manifest(out)
    assert manifest["count"] == 16
    assert all((out / v["file"]).stat().st_size == v["bytes"] for v in manifest["variants"])
    assert all(v["fragments"] > 1 for v in manifest["variants"])


@pytest.mark.parametrize("n", [1, 16, 33, 256])
def test_nearest_site_in_numpy_and_in_plain_floats_agree_bit_for_bit(
    n: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Large sets search in numpy, small ones in plain floats: the same index (ties: the
    lowest) and the same distance, to the bit, on random sets with repeated sites."""
    from cleave.variants import pick as pick_module

    rng = np.random.default_rng(n)
    sites = rng.normal(size=(n, 3))
    sites[n // 2] = sites[0]  # a tie
    normals = np.tile([0.0, 0.0, 1.0], (n, 1))
    index = VariantIndex(sites, normals, [f"var_{i:032x}" for i in range(n)])
    points = [*sites, *rng.normal(scale=3.0, size=(50, 3))]
    answers = {}
    for threshold in (0, 10**6):  # numpy always; plain floats always
        monkeypatch.setattr(pick_module, "NUMPY_SITES", threshold)
        answers[threshold] = [index.pick(p) for p in points]
    for a, b, p in zip(answers[0], answers[10**6], points, strict=True):
        assert (a.index, a.distance) == (b.index, b.distance)
        k, d = _brute_force(sites.tolist(), list(p))
        assert a.index == k and a.distance == pytest.approx(d, rel=1e-12)
