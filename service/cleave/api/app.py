"""``create_app(settings)``: the FastAPI application."""

from __future__ import annotations

import logging
import time
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI
from pydantic import TypeAdapter

from cleave.allocator import keep_freed_memory
from cleave.api import backend, errors, frames
from cleave.api.auth import ApiKeyMiddleware
from cleave.api.config import Settings
from cleave.api.core import Core
from cleave.api.http import BodyLimitMiddleware
from cleave.api.json_limit import JsonBodyLimitMiddleware
from cleave.api.metrics import Metrics, MetricsMiddleware
from cleave.api.routes import fracture, health, jobs, meshes, patterns, variants, viewer
from cleave.api.schemas import MAX_JSON_BYTES, PatternCells, PatternParams, Problem
from cleave.engine import freeze_heap
from cleave.store import Store, open_store

log = logging.getLogger("cleave.api")

API_VERSION = "1.0.0"

DESCRIPTION = f"""
Cleave serves precomputed Voronoi fracture patterns: register meshes and patterns once,
then send impacts and receive fragments as fast as they are made.

* IDs are content hashes; immutable resources carry a strong `ETag` and
  `Cache-Control: {"public, max-age=31536000, immutable"}`, and `If-None-Match` gives `304`.
* Every error is an RFC 9457 `application/problem+json` object.
* When the service has an API key, every write (POST, DELETE) needs it, as
  `Authorization: Bearer <key>` or `X-API-Key: <key>`.

## The fragment stream (`{frames.MEDIA_TYPE}`)
{frames.__doc__}
"""


def create_app(settings: Settings | None = None, *, store: Store | None = None) -> FastAPI:
    """The Cleave ASGI app. The store opens, the built-ins are seeded and the engine is
    warmed in the lifespan start-up (before the first request is accepted)."""
    cfg = settings or Settings()
    metrics = Metrics()
    keep_freed_memory()  # requests reuse freed buffers instead of mapping them anew
    backend.set_engine_threads(cfg.engine_threads or None)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        core = Core(cfg, store if store is not None else open_store(cfg.store, cfg))
        core.on_job_done = lambda job: metrics.jobs.labels(job.kind, job.status).inc()
        core.results.on_store_failure = lambda exc: metrics.store_failures.inc()
        core.results.on_fractured = metrics.fractured
        core.results.on_cache_hit = metrics.cache_hits.inc
        app.state.core = core
        try:
            await core.pool.run(startup, core)
            yield
        finally:
            core.shutdown()

    app = FastAPI(
        title="Cleave",
        version=API_VERSION,
        description=DESCRIPTION,
        lifespan=lifespan,
        openapi_url="/openapi.json",
        docs_url="/docs",
        redoc_url=None,
    )
    app.state.metrics = metrics
    app.state.settings = cfg
    errors.install(app)
    # Per-hit routes first: Starlette matches routes in order, and a swap or health check
    # should not pay for trying every other route.
    for module in (health, variants, patterns, meshes, fracture, jobs, viewer):
        app.include_router(module.router)
    app.add_middleware(errors.InternalErrorMiddleware)  # innermost: keeps connections alive
    app.add_middleware(BodyLimitMiddleware, limit=cfg.max_body_bytes)
    app.add_middleware(JsonBodyLimitMiddleware, limit=min(cfg.max_body_bytes, MAX_JSON_BYTES))
    # Outside the body limit and the routes: a write without the key is refused before
    # any of its body is read or parsed.
    app.add_middleware(ApiKeyMiddleware, key=cfg.api_key)
    app.add_middleware(MetricsMiddleware, metrics=metrics)
    app.openapi = lambda: _openapi(app)  # type: ignore[method-assign]
    return app


def startup(core: Core) -> None:
    """Seed the store and warm the engine (run in a worker thread)."""
    t = time.perf_counter()
    if core.settings.seed:
        log.info("start-up: seeding the built-in patterns and the sample mesh")
        core.patterns.seed_builtins()
        core.meshes.seed_sample()
        log.info("start-up: seeded in %.1f s", time.perf_counter() - t)
    if core.settings.warm:
        log.info(
            "start-up: warming the engine (loads numba's kernel cache; a checkout that "
            "never ran `cleave warm` compiles it first, for minutes)"
        )
        w = time.perf_counter()
        core.warm_engine()
        log.info("start-up: engine warm in %.1f s", time.perf_counter() - w)
    freeze_heap()
    core.warm = True


def _openapi(app: FastAPI) -> dict[str, Any]:
    if app.openapi_schema is not None:
        return app.openapi_schema
    from fastapi.openapi.utils import get_openapi

    spec = get_openapi(
        title=app.title,
        version=app.version,
        description=app.description,
        routes=app.routes,
        tags=[
            {"name": "patterns", "description": "Voronoi fracture patterns"},
            {"name": "meshes", "description": "prepared meshes (upload runs a job)"},
            {"name": "fracture", "description": "fracture requests and their results"},
            {"name": "variants", "description": "swap variants: pre-fractured versions by site"},
            {"name": "jobs", "description": "background jobs"},
            {"name": "health", "description": "liveness, readiness, metrics"},
        ],
    )
    schemas = spec.setdefault("components", {}).setdefault("schemas", {})
    ref = "#/components/schemas/{model}"
    extra = {
        "PatternParams": TypeAdapter(PatternParams).json_schema(ref_template=ref),
        "PatternCells": PatternCells.model_json_schema(ref_template=ref),
        "Problem": Problem.model_json_schema(ref_template=ref),
    }
    for name, schema in extra.items():
        for sub, sub_schema in schema.pop("$defs", {}).items():
            schemas.setdefault(sub, sub_schema)
        schemas[name] = schema
    _problem_responses(spec)
    app.openapi_schema = spec
    return spec


def _problem_responses(spec: dict[str, Any]) -> None:
    """Every 4xx/5xx response is ``application/problem+json`` with the Problem schema."""
    problem = {errors.PROBLEM_JSON: {"schema": {"$ref": "#/components/schemas/Problem"}}}
    for path_item in spec.get("paths", {}).values():
        for op in path_item.values():
            responses = op.setdefault("responses", {})
            for code in ("400", "404", "422", "500"):
                responses.setdefault(code, {"description": "see the problem detail"})
            if "requestBody" in op:
                responses.setdefault("413", {"description": "request body over the limit"})
                responses.setdefault("415", {"description": "unsupported Content-Type"})
            for code, resp in responses.items():
                if code[0] in "45":
                    resp["content"] = problem
                    resp.setdefault("description", "problem")
                    if code == "503":
                        resp["headers"] = {
                            "Retry-After": {
                                "description": "seconds to wait before retrying",
                                "schema": {"type": "integer"},
                            }
                        }
