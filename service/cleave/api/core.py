"""The service core: the composition root the routes reach. It owns the settings, the
store, the work pool, the jobs and the retention, and composes the services that hold
the logic and its caches: :attr:`Core.patterns`, :attr:`Core.meshes` and
:attr:`Core.results`. It knows nothing of HTTP beyond raising
:class:`~cleave.api.errors.ProblemError` for service limits.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from cleave.api import backend
from cleave.api.config import Settings
from cleave.api.jobs import Job, JobManager
from cleave.api.retention import Retention
from cleave.api.services.meshes import Meshes
from cleave.api.services.patterns import Patterns
from cleave.api.services.results import Results
from cleave.api.workers import WorkPool
from cleave.store import Store


class Core:
    """Shared service state (one per app)."""

    def __init__(self, settings: Settings, store: Store) -> None:
        self.settings = settings
        self.store = store
        self.pool = WorkPool(settings.worker_count, settings.queue_size, settings.retry_after)
        self.jobs = JobManager(self.pool, settings.job_history, store)
        self.retention = Retention(store, settings.retention_days, settings.retention_bytes)
        self.retention.start()
        self.patterns = Patterns(settings, store, self.pool)
        self.meshes = Meshes(settings, store, self.jobs, self.job_done)
        self.results = Results(store, self.retention, self.pool, self.patterns, self.meshes)
        #: called with each finished job (metrics)
        self.on_job_done: Callable[[Job], None] | None = None
        self.warm = False
        self.engine_info: dict[str, Any] = {}

    def job_done(self, job: Job) -> None:
        """Report a finished job (:attr:`on_job_done`)."""
        if self.on_job_done is not None:
            self.on_job_done(job)

    def warm_engine(self) -> None:
        """Load the built-in patterns and run one fracture of the sample mesh, so the first
        request finds compiled kernels and warm caches."""
        mesh = None
        if "sample" in self.meshes.aliases:
            mesh = self.meshes.load(self.meshes.aliases["sample"])
        pattern = self.patterns.load_named().get("uniform-64")
        self.engine_info = backend.warm(mesh if pattern is not None else None, pattern)

    def flush(self, timeout: float = 60.0) -> None:
        """Block until every background store write has finished (benchmarks, tests)."""
        self.results.flush(timeout)

    def shutdown(self) -> None:
        """Stop the workers; finish pending store writes."""
        self.pool.shutdown()
        self.results.shutdown()
        self.jobs.shutdown()
        self.retention.stop()
