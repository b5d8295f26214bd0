"""The fracture viewer (``/viewer``) and the service's index page (``/``).

The viewer is a static page built from ``viewer/`` (three.js, Rapier, esbuild) into
``cleave/api/static/viewer``, which ships inside the Python package: nothing is fetched
from elsewhere at run time. Its assets answer with a strong ``ETag`` (their hash) and
``Cache-Control: no-cache`` (revalidated on every load, ``304`` when unchanged), since
their names carry no hash. None of these routes is part of the API description.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import cache
from importlib import resources

from fastapi import APIRouter, Request, Response
from starlette.responses import HTMLResponse, RedirectResponse

from cleave.api.errors import ProblemError

router = APIRouter(include_in_schema=False)

#: Media types of the files the viewer build writes.
MEDIA = {
    ".html": "text/html; charset=utf-8",
    ".js": "text/javascript; charset=utf-8",
    ".css": "text/css; charset=utf-8",
}

INDEX = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>Cleave</title>
<link rel="icon" href="data:,">
<style>body{font:15px/1.5 system-ui,sans-serif;margin:3em auto;max-width:40em;padding:0 1em}
a{color:#c3560d}</style></head>
<body><h1>Cleave</h1>
<p>Precomputed fracture patterns as a service.</p>
<ul>
<li><a href="viewer">Fracture viewer</a>: click a mesh to break it, watch the fragments fall</li>
<li><a href="docs">API documentation</a> and the <a href="openapi.json">OpenAPI description</a></li>
<li><a href="readyz">Readiness</a> · <a href="metrics">metrics</a></li>
</ul></body></html>
"""


@dataclass(frozen=True)
class Asset:
    body: bytes
    media_type: str
    etag: str


@cache
def assets() -> dict[str, Asset]:
    """The viewer's files by name (read once; empty when the package lacks them)."""
    folder = resources.files("cleave.api").joinpath("static", "viewer")
    found: dict[str, Asset] = {}
    if not folder.is_dir():
        return found
    for entry in folder.iterdir():
        suffix = "." + entry.name.rsplit(".", 1)[-1]
        if entry.is_file() and suffix in MEDIA:
            body = entry.read_bytes()
            tag = f'"{hashlib.sha256(body).hexdigest()[:32]}"'
            found[entry.name] = Asset(body, MEDIA[suffix], tag)
    return found


def _serve(request: Request, name: str) -> Response:
    asset = assets().get(name)
    if asset is None:
        if "index.html" not in assets():
            raise ProblemError(404, "the viewer's files are not installed (run make viewer-build)")
        raise ProblemError(404, f"the viewer has no file {name!r}")
    headers = {"ETag": asset.etag, "Cache-Control": "no-cache"}
    if request.headers.get("if-none-match") == asset.etag:
        return Response(status_code=304, headers=headers)
    return Response(asset.body, media_type=asset.media_type, headers=headers)


@router.get("/")
async def index() -> HTMLResponse:
    """Links to the viewer, the API documentation and the health endpoints."""
    return HTMLResponse(INDEX)


@router.get("/viewer")
async def viewer_page(request: Request) -> Response:
    """The viewer's page."""
    return _serve(request, "index.html")


@router.get("/viewer/")
async def viewer_slash() -> Response:
    """``/viewer/`` is ``/viewer`` (the page's asset paths are relative to it)."""
    return RedirectResponse("../viewer", status_code=308)


@router.get("/viewer/{name}")
async def viewer_asset(name: str, request: Request) -> Response:
    """One of the viewer's files (``viewer.js``, ``vendor.js``, ``viewer.css``)."""
    if name == "index.html":
        return RedirectResponse("../viewer", status_code=308)
    return _serve(request, name)
