"""``/healthz`` (alive), ``/readyz`` (warm and accepting work), ``/metrics``."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request, Response
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

from cleave.api.deps import CoreDep
from cleave.api.errors import ProblemError
from cleave.api.schemas import Health, Ready

router = APIRouter(tags=["health"])


_HEALTHY = b'{"status":"ok"}'


@router.get(
    "/healthz",
    operation_id="getHealth",
    summary="Liveness",
    response_class=Response,
    responses={200: {"model": Health, "description": "Successful Response"}},
)
async def healthz() -> Response:
    # prebuilt bytes, no response model to validate: the cheapest route (the swap
    # benchmark's reference)
    return Response(_HEALTHY, media_type="application/json")


@router.get(
    "/readyz",
    operation_id="getReadiness",
    summary="Readiness: the engine is warm and the store is open",
    response_model=Ready,
    responses={503: {"description": "still warming up; retry after `Retry-After` seconds"}},
)
async def readyz(core: CoreDep) -> dict[str, Any]:
    if not core.warm:
        raise ProblemError(
            503,
            "the service is still warming up",
            headers={"Retry-After": str(core.settings.retry_after)},
            slug="warming-up",
        )
    return {
        "status": "ready",
        "workers": core.pool.workers,
        "queued": core.pool.admitted,
        "engine": core.engine_info,
    }


@router.get(
    "/metrics",
    operation_id="getMetrics",
    summary="Prometheus metrics (text exposition format)",
    response_class=Response,
    responses={200: {"content": {"text/plain": {"schema": {"type": "string"}}}}},
)
async def metrics(request: Request, core: CoreDep) -> Response:
    m = request.app.state.metrics
    m.busy.set(core.pool.admitted)
    return Response(generate_latest(m.registry), media_type=CONTENT_TYPE_LATEST)
