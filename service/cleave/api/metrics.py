"""Prometheus metrics: one registry per app, a pure-ASGI middleware (streaming-safe)."""

from __future__ import annotations

import time
from typing import Any

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram
from starlette.types import ASGIApp, Message, Receive, Scope, Send


class Metrics:
    """The service's metrics."""

    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        self.requests = Counter(
            "cleave_http_requests_total",
            "HTTP requests by route template, method and status",
            ["route", "method", "status"],
            registry=self.registry,
        )
        self.latency = Histogram(
            "cleave_http_request_seconds",
            "Time to the end of the response body, by route template",
            ["route", "method"],
            registry=self.registry,
            buckets=(0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10),
        )
        self.fragments = Counter(
            "cleave_fragments_total", "Fragments streamed or returned", registry=self.registry
        )
        self.fracture_seconds = Histogram(
            "cleave_fracture_seconds",
            "Engine time per fracture",
            registry=self.registry,
            buckets=(0.005, 0.01, 0.016, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5),
        )
        self.fallbacks = Counter(
            "cleave_fracture_fallbacks_total",
            "Fractures cut by the manifold3d fallback, by the fast kernel's failed check",
            ["check"],
            registry=self.registry,
        )
        self.store_failures = Counter(
            "cleave_store_write_failures_total",
            "Finished results that could not be stored (the client got a problem)",
            registry=self.registry,
        )
        self.cache_hits = Counter(
            "cleave_result_cache_hits_total",
            "Fracture results served from the store",
            registry=self.registry,
        )
        self.jobs = Counter(
            "cleave_jobs_total",
            "Finished jobs by kind and status",
            ["kind", "status"],
            registry=self.registry,
        )
        self.busy = Gauge(
            "cleave_worker_tasks", "CPU-heavy tasks running or waiting", registry=self.registry
        )

    def fractured(self, seconds: float, fragments: int, fallback: dict[str, str] | None) -> None:
        """Count one computed fracture: its time, fragments and any fallback's reason."""
        self.fracture_seconds.observe(seconds)
        self.fragments.inc(fragments)
        if fallback is not None:
            self.fallbacks.labels(fallback["check"]).inc()


class MetricsMiddleware:
    """Counts every request and times it to the end of its body."""

    def __init__(self, app: ASGIApp, metrics: Metrics) -> None:
        self.app = app
        self.metrics = metrics

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        start = time.perf_counter()
        status = [500]

        async def tracking_send(message: Message) -> None:
            if message["type"] == "http.response.start":
                status[0] = int(message["status"])
            await send(message)

        try:
            await self.app(scope, receive, tracking_send)
        finally:
            route: Any = scope.get("route")
            template = getattr(route, "path", None) or "unmatched"
            method = scope.get("method", "")
            self.metrics.requests.labels(template, method, str(status[0])).inc()
            self.metrics.latency.labels(template, method).observe(time.perf_counter() - start)
