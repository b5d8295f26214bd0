"""The fracture viewer in a real browser against a real server: it loads cleanly, a click
fractures the sample (one fragment mesh per streamed fragment), the fragments fall onto
the floor, a fragment fractures again, swap mode shows the sites and loads a variant,
uploads report their progress and their problems, the API key stays for the session."""

from __future__ import annotations

import base64
import io
import json
import textwrap
import zipfile
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
import trimesh
from PIL import Image

from tests.conftest import mesh_path
from tests.viewer.conftest import Server, Viewer, launch
from tests.viewer.images import check_picture

#: A contact solver lets resting bodies sink by a sliver: below the floor means more.
FLOOR_TOLERANCE = 0.01


def fracture_sample(viewer: Viewer) -> dict[str, Any]:
    """Click the mesh's centre; return the state once every fragment has arrived."""
    viewer.click_at(viewer.hook("v.pagePoint()"))
    viewer.wait("s.stream !== null && s.busy === 0")
    return viewer.state()


def test_page_loads_without_console_errors(viewer: Viewer) -> None:
    state = viewer.state()
    assert state["ready"] and state["meshVisible"] and state["error"] is None
    sample = httpx.get(f"{viewer.server.url}/v1/meshes/sample").json()
    assert state["mesh"] == sample["id"]
    assert viewer.page.title() == "Cleave viewer"
    assert viewer.page.locator("#mesh-info").inner_text().count("1280") >= 1
    assert viewer.console.unexpected() == []
    check_picture(*viewer.pictures("loaded"), centre=(0.5, 0.5))


def test_click_fractures_the_sample_and_the_fragments_fall(viewer: Viewer) -> None:
    state = fracture_sample(viewer)
    tail = state["stream"]["trailer"]
    assert tail["status"] == "ok" and tail["fragments"] > 10
    assert state["fragmentMeshes"] == state["fragments"] == tail["fragments"]
    assert state["bodies"] == tail["fragments"]
    assert state["shapes"] >= tail["fragments"]
    assert not state["meshVisible"]
    stats = viewer.page.locator("#stats").inner_text()
    assert f"{tail['fragments']} fragments" in stats and "KiB" in stats
    check_picture(*viewer.pictures("fractured"))

    before = {f["id"]: f for f in viewer.hook("v.fragments()")}
    viewer.hook("v.step(Math.round(1 / v.stepSeconds))")
    after = {f["id"]: f for f in viewer.hook("v.fragments()")}
    state = viewer.state()
    assert abs(state["time"] - 1.0) < 1e-6
    drops = [before[k]["com"][1] - after[k]["com"][1] for k in before]
    assert sum(drops) / len(drops) > 0.05 * state["size"], "the fragments did not fall"
    assert sum(d > 0 for d in drops) >= 0.8 * len(drops)
    lowest = min(f["minY"] for f in after.values())
    assert lowest >= state["floorY"] - FLOOR_TOLERANCE * state["size"], (lowest, state["floorY"])
    check_picture(*viewer.pictures("fallen"))
    viewer.screenshot("page.png", whole_page=True)
    assert viewer.console.unexpected() == []


def test_a_fragment_fractures_again(viewer: Viewer) -> None:
    first = fracture_sample(viewer)
    ids = {f["id"] for f in viewer.hook("v.fragments()")}
    largest = max(viewer.hook("v.fragments()"), key=lambda f: f["maxY"] - f["minY"])
    viewer.click_at(viewer.hook("v.pagePoint(arg)", largest["id"]))
    viewer.wait(f"s.stream.source !== {json.dumps(first['mesh'])}")
    state = viewer.state()
    source = state["stream"]["source"]
    assert source in ids, "a fragment of the first fracture was fractured"
    children = state["stream"]["trailer"]["fragments"]
    assert children >= 1
    now = viewer.hook("v.fragments()")
    assert source not in {f["id"] for f in now}
    assert len(now) == len(ids) - 1 + children == state["fragmentMeshes"]
    assert sum(f["parent"] == source for f in now) == children
    assert viewer.console.unexpected() == []


def test_swap_mode_shows_the_sites_and_a_click_loads_a_variant(viewer: Viewer) -> None:
    viewer.hook("v.setMode('swap')")
    viewer.wait("s.busy === 0")
    viewer.page.fill("#vset-count", "4")
    viewer.page.click("#build-vset")
    viewer.wait("s.sites === 4 && s.variantSet !== null")
    state = viewer.state()
    check_picture(*viewer.pictures("sites"), centre=(0.5, 0.5))
    viewer.click_at(viewer.hook("v.pagePoint()"))
    viewer.wait("s.swap !== null")
    state = viewer.state()
    swap = state["swap"]
    assert swap["set_id"] == state["variantSet"] and swap["distance"] >= 0
    sets = httpx.get(f"{viewer.server.url}/v1/meshes/{state['mesh']}/variants").json()
    manifest = next(s for s in sets["sets"] if s["id"] == swap["set_id"])
    assert state["fragments"] == manifest["variants"][swap["index"]]["fragments"]
    assert state["fragmentMeshes"] == state["fragments"] == state["bodies"]
    assert state["shapes"] >= state["fragments"], "every variant body has its shapes"
    shown = viewer.page.locator("#swap-result").inner_text()
    assert swap["variant_id"] in shown and "from the click" in shown
    # Before the first set is built, listing the sets answers 404 (none yet).
    assert viewer.console.unexpected(allowed=("404",)) == []


def drop_file(viewer: Viewer, name: str, content: str | bytes) -> None:
    """Drop a file on the view, as a person dragging it from their desktop would."""
    raw = content.encode() if isinstance(content, str) else content
    viewer.page.evaluate(
        """([name, encoded]) => {
            const bytes = Uint8Array.from(atob(encoded), (c) => c.charCodeAt(0));
            const data = new DataTransfer();
            data.items.add(new File([bytes], name));
            const stage = document.getElementById("stage");
            for (const type of ["dragover", "drop"]) {
                const init = { dataTransfer: data, bubbles: true, cancelable: true };
                stage.dispatchEvent(new DragEvent(type, init));
            }
        }""",
        [name, base64.b64encode(raw).decode()],
    )


def test_an_invalid_upload_shows_the_problem(viewer: Viewer) -> None:
    junk = "this is not a mesh\n"
    drop_file(viewer, "broken.obj", junk)
    viewer.wait("s.error !== null")
    # The same upload over HTTP: the job's problem is what the page shows.
    headers = {"X-API-Key": viewer.server.api_key, "Content-Type": "model/obj"}
    job = httpx.post(f"{viewer.server.url}/v1/meshes", content=junk, headers=headers).json()
    for _ in range(600):
        job = httpx.get(f"{viewer.server.url}/v1/jobs/{job['id']}").json()
        if job["status"] in ("succeeded", "failed"):
            break
        viewer.page.wait_for_timeout(50)
    assert job["status"] == "failed"
    problem = job["error"]
    banner = viewer.page.locator("#error")
    assert banner.is_visible()
    assert viewer.page.locator("#error-title").inner_text() == problem["title"]
    assert viewer.page.locator("#error-detail").inner_text() == problem["detail"]
    assert viewer.state()["meshVisible"], "the mesh shown before stays"


def test_an_upload_reports_progress_and_shows_the_prepared_mesh(viewer: Viewer) -> None:
    box = textwrap.dedent(
        """\
        v 0 0 0
        v 1 0 0
        v 1 1 0
        v 0 1 0
        v 0 0 1
        v 1 0 1
        v 1 1 1
        v 0 1 1
        f 1 4 3
        f 1 3 2
        f 5 6 7
        f 5 7 8
        f 1 2 6
        f 1 6 5
        f 2 3 7
        f 2 7 6
        f 3 4 8
        f 3 8 7
        f 4 1 5
        f 4 5 8
        """
    )
    viewer.page.evaluate(
        """() => { window.progressSeen = [];
            new MutationObserver(() => window.progressSeen.push(
                Number(document.getElementById("job-progress").value))
            ).observe(document.getElementById("job-progress"), { attributes: true }); }"""
    )
    sample = viewer.state()["mesh"]
    drop_file(viewer, "unit box.obj", box)
    viewer.wait(f"s.mesh !== {json.dumps(sample)}")
    state = viewer.state()
    mesh = httpx.get(f"{viewer.server.url}/v1/meshes/{state['mesh']}").json()
    assert mesh["name"] == "unit-box" and mesh["triangles"] == 12
    seen = viewer.page.evaluate("window.progressSeen")
    assert seen and seen == sorted(seen), seen
    assert state["error"] is None and state["meshVisible"]
    assert viewer.page.locator("#mesh").input_value() == mesh["id"]
    assert viewer.console.unexpected() == []


def test_the_api_key_is_entered_once_and_kept_for_the_session(viewer: Viewer) -> None:
    viewer.page.reload()
    viewer.wait("s.mesh !== null")
    assert viewer.page.locator("#api-key").input_value() == viewer.server.api_key
    viewer.hook("v.pause()")
    state = fracture_sample(viewer)
    assert state["error"] is None and state["fragments"] > 0
    # Without it, the write is refused and the page says why.
    viewer.page.fill("#api-key", "")
    viewer.page.dispatch_event("#api-key", "change")
    viewer.hook("v.setMode('fracture')")
    viewer.page.click("#restore")
    viewer.click_at(viewer.hook("v.pagePoint()"))
    viewer.wait("s.error !== null")
    assert viewer.page.locator("#error-title").inner_text() == "401 API key required"
    assert "API key" in viewer.page.locator("#error-detail").inner_text()


def test_a_new_pattern_from_generator_parameters_is_previewed(viewer: Viewer) -> None:
    viewer.page.click("#new-pattern summary")
    viewer.page.select_option("#pattern-kind", "uniform")
    viewer.page.fill("#pattern-fields input[name=cells]", "24")
    viewer.page.fill("#pattern-fields input[name=seed]", "5")
    viewer.page.click("#create-pattern")
    viewer.wait("s.previewCells === 24")
    chosen = viewer.page.locator("#pattern").input_value()
    info = httpx.get(f"{viewer.server.url}/v1/patterns/{chosen}").json()
    assert info["kind"] == "uniform" and info["cells"] == 24 and info["seed"] == 5
    assert viewer.console.unexpected() == []


def test_hulls_shapes_exploded_view_interior_and_reset(viewer: Viewer) -> None:
    mesh = httpx.get(f"{viewer.server.url}/v1/meshes/sample").json()
    viewer.page.check("#show-hulls")
    assert viewer.state()["hullLines"] == mesh["decomposition"]["pieces"] >= 1
    viewer.page.uncheck("#show-hulls")
    state = fracture_sample(viewer)
    assert state["hullLines"] == 0, "the hulls belong to the whole mesh"
    viewer.page.check("#draw-shapes")
    state = viewer.state()
    assert state["shapeLines"] == state["shapes"] >= state["fragments"]
    assert state["interiorMeshes"] > 0 and state["highlighted"] == 0
    viewer.page.check("#highlight-interior")
    assert viewer.state()["highlighted"] == state["interiorMeshes"]

    middle = np.mean(np.array(mesh["bounds"]), axis=0)

    def spread(fragments: list[dict[str, Any]]) -> float:
        """Mean distance of the fragments' drawn centres from the mesh's centre."""
        centres = np.array([f["centre"] for f in fragments])
        return float(np.linalg.norm(centres - middle, axis=1).mean())

    spawn = viewer.hook("v.fragments()")
    viewer.page.locator("#explode").fill("1")
    exploded = viewer.hook("v.fragments()")
    assert [f["com"] for f in exploded] == [f["com"] for f in spawn], "the bodies stay"
    assert spread(exploded) > 1.5 * spread(spawn), "the exploded view pushes the fragments out"
    viewer.page.locator("#explode").fill("0")
    assert spread(viewer.hook("v.fragments()")) == pytest.approx(spread(spawn))
    viewer.hook("v.step(30)")
    moved = viewer.hook("v.fragments()")
    assert any(a["com"] != b["com"] for a, b in zip(spawn, moved, strict=True))
    viewer.page.click("#reset")
    back = viewer.hook("v.fragments()")
    for a, b in zip(spawn, back, strict=True):
        assert a["com"] == pytest.approx(b["com"], abs=1e-6)
    assert viewer.state()["time"] == 0
    assert viewer.console.unexpected() == []


def test_inspect_mode_shows_a_fragments_metadata(viewer: Viewer) -> None:
    fracture_sample(viewer)
    viewer.hook("v.setMode('inspect')")
    viewer.click_at(viewer.hook("v.pagePoint()"))
    viewer.page.wait_for_selector("#inspector:not([hidden])")
    text = viewer.page.locator("#inspector").inner_text()
    fragment_id = text.split("fragment ", 1)[1].split()[0]
    meta = httpx.get(f"{viewer.server.url}/v1/fragments/{fragment_id}").json()
    assert meta["id"] == fragment_id
    for label in ("volume", "mass", "bonds", "collision shapes", "parent"):
        assert label in text
    assert meta["parent_id"] in text
    assert viewer.state()["fragments"] > 0, "inspecting does not fracture"


def textured_glb() -> bytes:
    """A sphere with UVs and a checker texture (PNG), as a GLB."""
    image = Image.new("RGB", (64, 64))
    pixels = image.load()
    assert pixels is not None
    for i in range(64):
        for j in range(64):
            pixels[i, j] = (230, 40, 40) if (i // 8 + j // 8) % 2 else (40, 90, 230)
    sphere = trimesh.creation.icosphere(subdivisions=2)
    v = sphere.vertices
    uv = np.c_[0.5 + np.arctan2(v[:, 1], v[:, 0]) / (2 * np.pi), 0.5 + v[:, 2] / 2]
    sphere.visual = trimesh.visual.TextureVisuals(uv=uv, image=image)
    out = io.BytesIO()
    sphere.export(out, file_type="glb")
    return out.getvalue()


def test_source_textures_are_shown_whole_and_on_the_fragments(viewer: Viewer) -> None:
    sample = viewer.state()["mesh"]
    drop_file(viewer, "checker.glb", textured_glb())
    viewer.wait(f"s.mesh !== {json.dumps(sample)} || s.error !== null")
    state = viewer.state()
    assert state["error"] is None, state["error"]
    mesh = httpx.get(f"{viewer.server.url}/v1/meshes/{state['mesh']}").json()
    if mesh["source"].get("artifact_format_version", 1) < 2:
        pytest.skip("this service's prepared meshes keep no textures (artifact format 1)")
    assert state["textured"]["mesh"] == 1
    check_picture(*viewer.pictures("textured"), centre=(0.5, 0.5))
    state = fracture_sample(viewer)
    assert state["textured"]["fragments"] > 0
    assert viewer.console.unexpected() == []


def test_a_fragments_glb_physics_and_its_frame_metadata_agree(viewer: Viewer) -> None:
    """The two sources of a body (FRAG metadata; the GLB's OMI_physics_body / _shape, or
    its extras) give the same mass, centre of mass, inertia, velocities and shapes."""
    fracture_sample(viewer)
    for fragment in viewer.hook("v.fragments()")[:5]:
        both = viewer.page.evaluate("(id) => window.cleaveViewer.bodies(id)", fragment["id"])
        frame, glb = both["frame"], both["glb"]
        assert frame is not None and glb is not None
        # The metadata's tensor, and the page's own eigen-decomposition of it (used when
        # a body comes without the principal form), agree with the principal form.
        tensor = np.array(both["tensor"])
        scale = np.abs(tensor).max()
        assert np.allclose(frame["inertia"], tensor, atol=1e-9 * scale)
        assert np.allclose(both["eigen"]["inertia"], tensor, atol=1e-9 * scale)
        assert sorted(both["eigen"]["moments"]) == pytest.approx(
            sorted(np.linalg.eigvalsh(tensor)), rel=1e-9, abs=1e-12 * scale
        )
        assert glb["mass"] == pytest.approx(frame["mass"], rel=1e-9)
        assert glb["com"] == pytest.approx(frame["com"], abs=1e-6)
        assert np.allclose(glb["inertia"], frame["inertia"], atol=1e-6 * scale)
        assert glb["linearVelocity"] == pytest.approx(frame["linearVelocity"], abs=1e-6)
        assert glb["angularVelocity"] == pytest.approx(frame["angularVelocity"], abs=1e-6)
        assert len(glb["shapes"]) == len(frame["shapes"]) >= 1
        for a, b in zip(glb["shapes"], frame["shapes"], strict=True):
            pa, pb = np.array(a).reshape(-1, 3), np.array(b).reshape(-1, 3)
            assert pa.shape == pb.shape and np.allclose(pa, pb, atol=1e-5), "same hull points"


def spot_zip() -> bytes:
    """Spot (shared test mesh) with its texture through an MTL, zipped as an artist would."""
    obj = mesh_path("spot.obj").read_text(encoding="utf-8")
    texture = mesh_path("spot_texture.png").read_bytes()
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as archive:
        archive.writestr("spot.obj", "mtllib spot.mtl\nusemtl spot\n" + obj)
        archive.writestr("spot.mtl", "newmtl spot\nKd 1 1 1\nmap_Kd spot_texture.png\n")
        archive.writestr("spot_texture.png", texture)
    return out.getvalue()


def test_spot_with_its_texture_breaks_into_textured_fragments(viewer: Viewer) -> None:
    data = spot_zip()
    sample = viewer.state()["mesh"]
    drop_file(viewer, "spot.zip", data)
    viewer.wait(f"s.mesh !== {json.dumps(sample)} || s.error !== null", timeout_ms=300_000)
    state = viewer.state()
    assert state["error"] is None, state["error"]
    assert state["textured"]["mesh"] == 1, "the whole mesh shows its texture"
    state = fracture_sample(viewer)
    assert state["textured"]["fragments"] >= state["fragments"] // 2
    viewer.page.locator("#explode").fill("0.4")
    check_picture(*viewer.pictures("spot"))
    # The README's picture (docs/viewer.png is a copy): Spot's fragments, exploded.
    viewer.screenshot("page-spot.png", whole_page=True)
    assert viewer.console.unexpected() == []


def test_without_webgl_the_page_says_why(server: Server, pw: Any, tmp_path: Path) -> None:
    """Never a blank page: a browser without WebGL gets a message naming the failure."""
    context = launch(pw, tmp_path / "profile", "--disable-3d-apis")
    try:
        page = context.new_page()
        page.goto(f"{server.url}/viewer")
        page.wait_for_selector("#error:not([hidden])")
        assert page.locator("#error-title").inner_text() == "The 3D view cannot start"
        assert "WebGL" in page.locator("#error-detail").inner_text()
    finally:
        context.close()
