"""Background jobs (mesh preparation): status and progress for ``GET /v1/jobs/{id}``.

A job runs its function in the :class:`~cleave.api.workers.WorkPool`; the function gets
a progress callback (fraction 0…1). Jobs live in memory: the artifacts they produce are
in the store, so a restart loses only the progress of unfinished jobs. The newest
``history`` finished jobs are kept.
"""

from __future__ import annotations

import secrets
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

from cleave.api.errors import domain_problem
from cleave.api.workers import WorkPool
from cleave.errors import NotFoundError

JobStatus = Literal["queued", "running", "succeeded", "failed"]
Progress = Callable[[float], None]


@dataclass
class Job:
    """One job's state."""

    id: str
    kind: str
    status: JobStatus = "queued"
    progress: float = 0.0
    stage: str = "queued"
    created: float = field(default_factory=time.time)
    started: float | None = None
    finished: float | None = None
    result: dict[str, Any] | None = None
    error: dict[str, Any] | None = None

    def to_json(self) -> dict[str, Any]:
        """The job resource."""
        return {
            "id": self.id,
            "kind": self.kind,
            "status": self.status,
            "progress": round(self.progress, 4),
            "stage": self.stage,
            "created": self.created,
            "started": self.started,
            "finished": self.finished,
            "result": self.result,
            "error": self.error,
        }


class JobManager:
    """Creates jobs, runs them in the pool and remembers their state."""

    def __init__(self, pool: WorkPool, history: int) -> None:
        self.pool = pool
        self.history = history
        self._jobs: OrderedDict[str, Job] = OrderedDict()
        self._lock = threading.Lock()

    def submit(
        self,
        kind: str,
        fn: Callable[[Progress], dict[str, Any]],
        on_done: Callable[[Job], None] | None = None,
    ) -> Job:
        """Queue ``fn(progress)``; its returned dict becomes the job's ``result``."""
        job = Job(id="job_" + secrets.token_hex(12), kind=kind)

        def progress(fraction: float) -> None:
            job.progress = max(job.progress, min(1.0, max(0.0, float(fraction))))

        def run() -> None:
            job.status = "running"
            job.stage = "running"
            job.started = time.time()
            try:
                job.result = fn(progress)
            except BaseException as exc:
                job.error = domain_problem(exc, f"/v1/jobs/{job.id}")
                job.status = "failed"
                job.stage = "failed"
            else:
                job.progress = 1.0
                job.status = "succeeded"
                job.stage = "done"
            finally:
                job.finished = time.time()
                if on_done is not None:
                    on_done(job)

        with self._lock:
            self._jobs[job.id] = job
            self._trim()
        try:
            self.pool.submit(run)
        except BaseException:
            with self._lock:
                self._jobs.pop(job.id, None)
            raise
        return job

    def get(self, job_id: str) -> Job:
        """The job ``job_id``; :class:`NotFoundError` if unknown (or forgotten)."""
        with self._lock:
            job = self._jobs.get(job_id)
        if job is None:
            raise NotFoundError(f"no job {job_id}")
        return job

    def _trim(self) -> None:
        finished = [j.id for j in self._jobs.values() if j.finished is not None]
        for job_id in finished[: max(0, len(finished) - self.history)]:
            del self._jobs[job_id]
