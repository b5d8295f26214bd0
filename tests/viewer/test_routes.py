"""The viewer's routes without a browser: the index page links it, the page and its assets
are served from the package (ETag, 304), and the package data includes them."""

from __future__ import annotations

import re
import tomllib
from collections.abc import Iterator
from importlib import resources

import httpx
import pytest

from cleave.api.config import Settings
from tests.live_server import LiveServer, start_server
from tests.viewer.conftest import REPO

ASSETS = ("viewer.js", "vendor.js", "viewer.css")


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    store = tmp_path_factory.mktemp("viewer-routes") / "store"
    server = start_server(Settings(store=str(store), seed=False, warm=False))
    yield server
    server.stop()


def test_the_index_links_the_viewer(live: LiveServer) -> None:
    index = httpx.get(f"{live.url}/")
    assert index.status_code == 200 and index.headers["content-type"].startswith("text/html")
    assert 'href="viewer"' in index.text and 'href="docs"' in index.text


def test_the_page_names_its_assets_and_they_are_served(live: LiveServer) -> None:
    page = httpx.get(f"{live.url}/viewer")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    named = set(re.findall(r'(?:src|href)="viewer/([^"]+)"', page.text))
    assert named == {"viewer.js", "viewer.css"}
    for name in ASSETS:
        asset = httpx.get(f"{live.url}/viewer/{name}")
        assert asset.status_code == 200, name
        assert asset.headers["cache-control"] == "no-cache"
        again = httpx.get(
            f"{live.url}/viewer/{name}", headers={"If-None-Match": asset.headers["etag"]}
        )
        assert again.status_code == 304 and not again.content
    script = httpx.get(f"{live.url}/viewer/viewer.js")
    assert script.headers["content-type"].startswith("text/javascript")
    assert 'from"./vendor.js"' in script.text, "the app loads three.js and Rapier from vendor.js"
    assert "http://" not in page.text and "https://" not in page.text, "no CDN: works offline"


def test_unknown_files_are_problems_and_the_slash_redirects(live: LiveServer) -> None:
    missing = httpx.get(f"{live.url}/viewer/nothing.js")
    assert missing.status_code == 404
    assert missing.headers["content-type"] == "application/problem+json"
    assert "nothing.js" in missing.json()["detail"]
    for path in ("/viewer/", "/viewer/index.html"):
        moved = httpx.get(f"{live.url}{path}")
        assert moved.status_code == 308 and moved.headers["location"] == "../viewer"


def test_the_viewer_is_not_part_of_the_api_description(live: LiveServer) -> None:
    paths = httpx.get(f"{live.url}/openapi.json").json()["paths"]
    assert not [p for p in paths if p == "/" or p.startswith("/viewer")]


def test_the_package_data_ships_the_viewer() -> None:
    config = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
    assert "static/viewer/*" in config["tool"]["setuptools"]["package-data"]["cleave.api"]
    folder = resources.files("cleave.api").joinpath("static", "viewer")
    assert sorted(p.name for p in folder.iterdir()) == sorted(["index.html", *ASSETS])
    dockerignore = (REPO / ".dockerignore").read_text(encoding="utf-8")
    assert "!service/" in dockerignore, "the image's build context includes the package"
