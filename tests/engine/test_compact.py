"""Compact GLB output (``FractureOptions(compact=True)``): opt-in with its own result ID,
at most 40 % of the standard bytes on the bunny, decoding (meshoptimizer's decoder) to the
standard geometry within the quantization error, clean in the Khronos glTF-Validator (as
it is and decoded), and loaded by three.js with its MeshoptDecoder in Chromium."""

from __future__ import annotations

import copy
import json
import os
from functools import cache
from pathlib import Path
from typing import Any

import meshopt  # type: ignore[import-untyped]
import numpy as np
import pytest

import cleave_patterns
from cleave.engine import FractureOptions, FractureRequest, fracture, result_id
from cleave.engine.model import FractureResult
from cleave.engine.output.compact import MESHOPT, QUANTIZATION, compact_glb, read_glb
from cleave.engine.output.compact import write_glb_chunks as glb_of
from cleave.prep import DecomposeParams, PrepareParams, prepare_mesh
from tests.conftest import REPO
from tests.engine.conftest import prepared
from tests.prep.test_materials import full_glb

#: The issue's bound: compact bytes over standard bytes, bunny, uniform-200, all cells.
MAX_RATIO = 0.40
#: Largest angle between a normal and its 8-bit octahedral code (measured: 1.02°).
OCT_DEGREES = 1.5
THREE = REPO / "viewer" / "node_modules" / "three"
CHROMIUM = Path(os.environ.get("CLEAVE_CHROMIUM", "/usr/bin/chromium"))
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}
_TYPES = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32}
_TYPES[5126] = np.float32


def _bunny(compact: bool) -> FractureResult:
    request = FractureRequest((0.0, 0.1, 0.0), options=FractureOptions(compact=compact))
    return fracture(prepared("stanford-bunny.obj"), cleave_patterns.build("uniform-200"), request)


@cache
def bunny_glbs() -> tuple[bytes, bytes]:
    """The bunny's standard GLB and the compact GLB of the same fracture."""
    standard = _bunny(False).to_glb()
    return standard, compact_glb(standard)


@cache
def textured_result() -> FractureResult:
    """A box with every material feature (normal map: tangents; UVs in [0, 1])."""
    pm = prepare_mesh(full_glb(), "box.glb", PrepareParams(DecomposeParams(max_pieces=8)))
    lo, hi = pm.bounds
    pattern = cleave_patterns.generate(cleave_patterns.PatternSpec.create("uniform", 8, 1))
    centre = [float(x) for x in 0.5 * (lo + hi)]
    request = FractureRequest(centre, (0, 0, 1), None, float(np.linalg.norm(hi - lo)), 0)
    return fracture(pm, pattern, request)


def decompressed(glb: bytes) -> tuple[dict[str, Any], bytes]:
    """A compact GLB decoded with meshoptimizer's decoder into a plain glTF (one buffer:
    the decoded views, then the original chunk for the images)."""
    doc, binary = read_glb(glb)
    doc = copy.deepcopy(doc)
    decoded = bytearray(doc["buffers"][1]["byteLength"])
    for view in doc["bufferViews"]:
        ext = view.pop("extensions", {}).get(MESHOPT)
        if ext is None:
            view["byteOffset"] += len(decoded)
            continue
        data = binary[ext["byteOffset"] : ext["byteOffset"] + ext["byteLength"]]
        rows = meshopt.decode_gltf_buffer(
            data, ext["count"], ext["byteStride"], ext["mode"], ext.get("filter")
        )
        decoded[view["byteOffset"] : view["byteOffset"] + view["byteLength"]] = rows.tobytes()
        view["buffer"] = 0
    plain = bytes(decoded) + binary
    doc["buffers"] = [{"byteLength": len(plain)}]
    for key in ("extensionsUsed", "extensionsRequired"):
        doc[key] = [e for e in doc[key] if e != MESHOPT]
    return doc, plain


def values(doc: dict[str, Any], binary: bytes, index: int) -> np.ndarray:
    """Accessor ``index`` as float64 (count, width), normalized integers dequantized."""
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    dtype = np.dtype(_TYPES[acc["componentType"]])
    width = _WIDTH[acc["type"]]
    stride = view.get("byteStride", dtype.itemsize * width)
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    raw = np.frombuffer(binary, np.uint8, acc["count"] * stride, start).reshape(-1, stride)
    out = raw[:, : dtype.itemsize * width].copy().view(dtype).astype(np.float64)
    if acc.get("normalized"):
        out = np.maximum(out / np.iinfo(dtype).max, -1.0)
    return out


def _fragment_nodes(doc: dict[str, Any]) -> list[int]:
    return [int(i) for i in doc["scenes"][0]["nodes"]]


def check_geometry(standard: bytes, compact: bytes) -> None:
    """``compact`` decodes to ``standard``: every fragment node's frame, physics and
    extras as they were, its render mesh (on the child node) within the quantization
    error, collision shapes exactly."""
    sdoc, sbin = read_glb(standard)
    cdoc, cbin = decompressed(compact)
    assert QUANTIZATION in cdoc["extensionsRequired"]
    for i in _fragment_nodes(sdoc):
        snode, cnode = sdoc["nodes"][i], cdoc["nodes"][i]
        child = cdoc["nodes"][cnode["children"][0]]
        assert cnode["children"][1:] == snode.get("children", [])
        assert {k: v for k, v in cnode.items() if k != "children"} == {
            k: v for k, v in snode.items() if k not in ("children", "mesh")
        }  # translation, extras and OMI_physics_body exactly
        _check_mesh(sdoc, sbin, snode["mesh"], cdoc, cbin, child)
    for shape in sdoc["extensions"]["OMI_physics_shape"]["shapes"]:
        m = shape["convex"]["mesh"]
        (sp,), (cp,) = sdoc["meshes"][m]["primitives"], cdoc["meshes"][m]["primitives"]
        for name in ("POSITION",):
            a, b = sp["attributes"][name], cp["attributes"][name]
            assert np.array_equal(values(sdoc, sbin, a), values(cdoc, cbin, b))
            assert sdoc["accessors"][a]["min"] == cdoc["accessors"][b]["min"]
        s_tri, c_tri = values(sdoc, sbin, sp["indices"]), values(cdoc, cbin, cp["indices"])
        assert np.array_equal(_rotated(s_tri), _rotated(c_tri))


def _rotated(indices: np.ndarray) -> np.ndarray:
    """Triangles (flat indices) each turned to start at its smallest index (the same
    triangle, the same winding)."""
    tri = indices.astype(np.int64).reshape(-1, 3)
    corners = (np.argmin(tri, axis=1)[:, None] + np.arange(3)) % 3
    return np.take_along_axis(tri, corners, axis=1)


def _check_mesh(
    sdoc: dict[str, Any],
    sbin: bytes,
    m: int,
    cdoc: dict[str, Any],
    cbin: bytes,
    child: dict[str, Any],
) -> None:
    """The render mesh ``m``: triangle by triangle (the index codec may rotate a
    triangle's corners, keeping its winding), corners within the tolerances."""
    assert child["mesh"] == m
    centre, half = np.array(child["translation"]), child["scale"][0]
    assert child["scale"] == [half] * 3
    sprims, cprims = sdoc["meshes"][m]["primitives"], cdoc["meshes"][m]["primitives"]
    assert [p["material"] for p in sprims] == [p["material"] for p in cprims]
    for sp, cp in zip(sprims, cprims, strict=True):
        assert sp["attributes"].keys() == cp["attributes"].keys()
        s_idx = values(sdoc, sbin, sp["indices"]).astype(np.int64).reshape(-1, 3)
        c_idx = values(cdoc, cbin, cp["indices"]).astype(np.int64).reshape(-1, 3)
        want = values(sdoc, sbin, sp["attributes"]["POSITION"])[s_idx]
        got = centre + half * values(cdoc, cbin, cp["attributes"]["POSITION"])[c_idx]
        turns = [np.abs(np.roll(got, -k, axis=1) - want).max(axis=(1, 2)) for k in range(3)]
        turn = np.argmin(turns, axis=0)
        corners = (turn[:, None] + np.arange(3)) % 3
        c_idx = np.take_along_axis(c_idx, corners, axis=1)
        for name in sp["attributes"]:
            want = values(sdoc, sbin, sp["attributes"][name])[s_idx].reshape(len(s_idx) * 3, -1)
            got = values(cdoc, cbin, cp["attributes"][name])[c_idx].reshape(len(c_idx) * 3, -1)
            if name == "POSITION":
                got = centre + half * got
                assert np.abs(got - want).max() <= 0.5 * half / 32767 + 1e-7
            elif name in ("NORMAL", "TANGENT"):
                cos = np.einsum("ij,ij->i", got[:, :3], want[:, :3])
                cos /= np.linalg.norm(got[:, :3], axis=1)
                assert cos.min() >= np.cos(np.radians(OCT_DEGREES)), name
                if name == "TANGENT":
                    assert np.array_equal(np.sign(got[:, 3]), np.sign(want[:, 3]))
            else:
                assert np.abs(got - want).max() <= 1e-4 * max(1.0, np.abs(want).max()), name


def test_compact_is_opt_in_with_its_own_result_id() -> None:
    standard = FractureRequest((0.0, 0.1, 0.0))
    compact = FractureRequest((0.0, 0.1, 0.0), options=FractureOptions(compact=True))
    assert "compact" not in standard.to_json()["options"]  # the standard identity as before
    assert compact.to_json()["options"]["compact"] is True
    assert result_id("mesh_x", "pat_y", standard) != result_id("mesh_x", "pat_y", compact)
    with pytest.raises(ValueError, match="compact must be true or false"):
        FractureOptions(compact=1)  # type: ignore[arg-type]


def test_bunny_compact_is_at_most_40_percent_and_decodes_to_the_standard() -> None:
    standard, compact = bunny_glbs()
    result = _bunny(True)
    own = result.to_glb()  # the request option gives the compact output
    doc, _ = read_glb(own)
    assert doc["scenes"][0]["extras"]["result"] == result.id
    assert MESHOPT in doc["extensionsRequired"]
    ratio = len(own) / len(standard)
    assert ratio <= MAX_RATIO, f"compact is {ratio:.1%} of the standard bytes"
    assert abs(len(compact) - len(own)) <= 0.01 * len(own)  # only the IDs differ
    check_geometry(standard, compact)


def test_textured_fragments_decode_and_keep_their_images() -> None:
    result = textured_result()
    standard = result.to_glb()
    compact = compact_glb(standard)
    check_geometry(standard, compact)
    sdoc, sbin = read_glb(standard)
    cdoc, cbin = read_glb(compact)
    assert any("TANGENT" in p["attributes"] for m in cdoc["meshes"] for p in m["primitives"])
    for si, ci in zip(sdoc["images"], cdoc["images"], strict=True):
        sv, cv = sdoc["bufferViews"][si["bufferView"]], cdoc["bufferViews"][ci["bufferView"]]
        s_at, c_at = sv["byteOffset"], cv["byteOffset"]
        assert sbin[s_at : s_at + sv["byteLength"]] == cbin[c_at : c_at + cv["byteLength"]]
    one = result.fragments[0]
    check_geometry(one.to_glb(), one.to_glb(compact=True))


def test_compact_glb_is_valid(tmp_path: Path, gltf_validate) -> None:  # type: ignore[no-untyped-def]
    """No errors as it is (the validator cannot look inside EXT_meshopt_compression and
    says so) and decoded (where it checks every accessor, bounds and quantized types)."""
    _, compact = bunny_glbs()
    cases = {
        "bunny": compact,
        "bunny-decoded": glb_of(*decompressed(compact)),
        "textured": compact_glb(textured_result().to_glb()),
    }
    cases["textured-decoded"] = glb_of(*decompressed(cases["textured"]))
    for name, data in cases.items():
        path = tmp_path / f"{name}.glb"
        path.write_bytes(data)
        issues = gltf_validate(path)["issues"]
        assert issues["numErrors"] == 0, (name, issues["messages"][:5])
        if "decoded" in name:  # the validator knows KHR_mesh_quantization
            assert not any(QUANTIZATION in m["message"] for m in issues["messages"])


_PAGE = """<!doctype html><html><head><script type="importmap">
{"imports": {"three": "/three/build/three.module.js", "three/addons/": "/three/examples/jsm/"}}
</script><script type="module">
import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
import { MeshoptDecoder } from "three/addons/libs/meshopt_decoder.module.js";
window.inspect = async (url) => {
  const loader = new GLTFLoader();
  loader.setMeshoptDecoder(MeshoptDecoder);
  const gltf = await loader.loadAsync(url);
  gltf.scene.updateMatrixWorld(true);
  return gltf.scene.children.map((node) => {
    const positions = new Set();
    let type = null;
    node.traverse((o) => {
      if (o.isMesh) {
        positions.add(o.geometry.attributes.position);
        type = o.geometry.attributes.position.array.constructor.name;
      }
    });
    const box = new THREE.Box3().setFromObject(node, true);
    const counts = [...positions].map((p) => p.count);
    return { name: node.name, counts, type, min: box.min.toArray(), max: box.max.toArray(),
             position: node.position.toArray() };
  });
};
window.ready = true;
</script></head><body></body></html>"""


@pytest.mark.slow
def test_three_js_loads_the_compact_bunny() -> None:
    if (
        not CHROMIUM.exists()
        or not (THREE / "examples/jsm/libs/meshopt_decoder.module.js").is_file()
    ):
        pytest.skip("needs Debian's chromium and viewer/node_modules (make test-setup)")
    from playwright.sync_api import sync_playwright

    standard, compact = bunny_glbs()
    sdoc, _ = read_glb(standard)

    def serve(route: Any) -> None:
        path = route.request.url.removeprefix("http://cleave.test")
        if path == "/":
            route.fulfill(body=_PAGE, content_type="text/html")
        elif path == "/bunny.glb":
            route.fulfill(body=compact, content_type="model/gltf-binary")
        elif path.startswith("/three/") and (THREE / path[len("/three/") :]).is_file():
            body = (THREE / path[len("/three/") :]).read_bytes()
            route.fulfill(body=body, content_type="text/javascript")
        else:
            route.fulfill(status=404)

    with sync_playwright() as pw:
        browser = pw.chromium.launch(
            executable_path=str(CHROMIUM), args=["--no-sandbox", "--disable-gpu"]
        )
        try:
            page = browser.new_page()
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.route("http://cleave.test/**", serve)
            page.goto("http://cleave.test/")
            page.wait_for_function("() => window.ready === true")
            loaded = page.evaluate("() => window.inspect('/bunny.glb')")
        finally:
            browser.close()
    assert errors == []
    fragments = _fragment_nodes(sdoc)
    assert [f["name"] for f in loaded] == [sdoc["nodes"][i]["name"] for i in fragments]
    for f, i in zip(loaded, fragments, strict=True):
        node = sdoc["nodes"][i]
        acc = sdoc["accessors"][
            sdoc["meshes"][node["mesh"]]["primitives"][0]["attributes"]["POSITION"]
        ]
        assert f["counts"] == [acc["count"]] and f["type"] == "Int16Array"
        assert f["position"] == pytest.approx(node["translation"], abs=1e-7)
        extent = max(h - lo for lo, h in zip(acc["min"], acc["max"], strict=True))
        tol = 1e-4 * extent + 1e-6
        want_lo = np.add(node["translation"], acc["min"])
        want_hi = np.add(node["translation"], acc["max"])
        assert np.allclose(f["min"], want_lo, atol=tol) and np.allclose(f["max"], want_hi, atol=tol)


def test_compact_without_meshes_is_unchanged() -> None:
    empty = glb_of({"asset": {"version": "2.0"}, "scenes": [{"nodes": []}], "scene": 0}, b"")
    assert compact_glb(empty) == empty


def test_cli_compact_flag(tmp_path: Path) -> None:
    from click.testing import CliRunner

    from cleave.api.sample import SAMPLE_FILENAME, sample_obj
    from cleave.cli import cli

    mesh = tmp_path / SAMPLE_FILENAME
    mesh.write_bytes(sample_obj())
    sizes = {}
    for flag in ((), ("--compact",)):
        out = tmp_path / f"rock{len(flag)}.glb"
        args = ["fracture", str(mesh), "-p", "uniform-64", "--impact", "0,0,0.7", "-o", str(out)]
        res = CliRunner().invoke(cli, [*args, *flag, "--json"])
        assert res.exit_code == 0, res.output
        summary = json.loads(res.output)
        assert summary["request"]["options"].get("compact", False) is bool(flag)
        doc, _ = read_glb(out.read_bytes())
        assert (MESHOPT in doc.get("extensionsRequired", [])) is bool(flag)
        sizes[bool(flag)] = summary["bytes"]
    assert sizes[True] < 0.6 * sizes[False]  # a small mesh: the JSON weighs more (50 %)


def test_bench_table_has_the_compact_column_only_with_its_figures() -> None:
    from cleave_bench.table import fracture_table

    report = json.loads((REPO / "docs" / "bench" / "fracture.json").read_text())
    for case in report["cases"]:  # as a bench from before the compact output wrote it
        case.pop("compact_glb_bytes", None)
        case.pop("compact_ms", None)
    assert "compact KB" not in fracture_table(report)
    for case in report["cases"]:
        case["compact_glb_bytes"] = case["glb_bytes"] // 4
    lines = fracture_table(report).splitlines()
    assert "| compact KB |" in lines[0] and lines[1].count("|") == lines[0].count("|")
    assert all("(25%)" in line for line in lines[2 : 2 + len(report["cases"])])


def test_compact_metadata_has_float32_hulls_as_short_decimals() -> None:
    """A compact result's FRAG JSON gives the hulls at the GLB's precision: each vertex
    reads back as the float32 of the exact one, written as its shortest decimal."""
    from tests.engine.test_procedural import shape

    pm = shape("torus")
    lo, hi = pm.bounds
    centre = [float(x) for x in 0.5 * (lo + hi)]
    request = FractureRequest(centre, None, None, float(np.linalg.norm(hi - lo)), 2)
    fragment = fracture(pm, cleave_patterns.build("uniform-64"), request).fragments[0]
    exact, short = fragment.metadata(), fragment.metadata(compact=True)
    assert {k: v for k, v in short.items() if k != "hulls"} == {
        k: v for k, v in exact.items() if k != "hulls"
    }
    assert len(short["hulls"]) == len(exact["hulls"]) == len(fragment.hulls) > 0
    for e, s, hull in zip(exact["hulls"], short["hulls"], fragment.hulls, strict=True):
        assert s["triangles"] == e["triangles"]
        want = (hull.vertices - fragment.center_of_mass).astype(np.float32)
        got = np.array(s["vertices"], dtype=np.float64)
        assert np.array_equal(got.astype(np.float32), want)  # the same float32 values
        # each is the float its float32's shortest decimal reads as
        assert all(float(str(np.float32(x))) == x for x in got.reshape(-1).tolist())
    text = [json.dumps([h["vertices"] for h in m["hulls"]]) for m in (exact, short)]
    assert len(text[1]) < 0.7 * len(text[0])


def test_bunny_compact_stream_is_at_most_40_percent() -> None:
    """The fragment stream of a compact result (FRAG JSON with float32 hulls, compact
    GLBs) against the standard stream's bytes, bunny, uniform-200, all cells."""
    from cleave.api import frames
    from cleave.api.backend import fragment_out

    sizes = []
    for compact in (False, True):
        frags = _bunny(compact).fragments
        sizes.append(
            sum(
                len(frames.fragment(o.meta, o.glb))
                for o in (fragment_out(f, compact) for f in frags)
            )
        )
    assert sizes[1] <= MAX_RATIO * sizes[0], f"compact stream is {sizes[1] / sizes[0]:.1%}"
