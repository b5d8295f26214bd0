"""Background jobs (mesh preparation, variant sets): status and progress for
``GET /v1/jobs/{id}``.

A job runs its function in the :class:`~cleave.api.workers.WorkPool`; the function gets
a progress callback (fraction 0…1). Every state change is written to the store
(:meth:`~cleave.store.Store.put_job`; progress at most every ``PROGRESS_WRITE_SECONDS``,
the outcome flushed to disk), so any replica sharing the store answers for any job, and
a restart keeps every finished job's outcome. While a job is queued or running its
process refreshes the state's ``heartbeat``; a queued or running state not refreshed for
``STALE_SECONDS`` lost its process (a crash, a restart) and reads as ``failed`` with a
problem saying so. The newest ``history`` finished jobs are also kept in memory.
"""

from __future__ import annotations

import logging
import secrets
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

from cleave.api.errors import domain_problem, problem_body
from cleave.api.workers import WorkPool
from cleave.errors import NotFoundError
from cleave.store import Store
from cleave.store.base import check_job_id

JobStatus = Literal["queued", "running", "succeeded", "failed"]
Progress = Callable[[float], None]

log = logging.getLogger("cleave.api")

#: How often a process refreshes the state of its queued and running jobs.
HEARTBEAT_SECONDS = 10.0
#: A queued or running job whose state is older than this has lost its process.
STALE_SECONDS = 60.0
#: Progress is written to the store at most this often (the outcome always).
PROGRESS_WRITE_SECONDS = 0.5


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

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> Job:
        """The job a stored state describes (a stale unfinished one as ``failed``)."""
        job = cls(
            id=str(state["id"]),
            kind=str(state["kind"]),
            status=state["status"],
            progress=float(state["progress"]),
            stage=str(state["stage"]),
            created=float(state["created"]),
            started=state.get("started"),
            finished=state.get("finished"),
            result=state.get("result"),
            error=state.get("error"),
        )
        beat = float(state.get("heartbeat", 0.0))
        if job.finished is None and time.time() - beat > STALE_SECONDS:
            job.status, job.stage, job.finished = "failed", "failed", beat
            job.error = problem_body(
                503,
                "job-interrupted",
                "Job interrupted",
                "the service process running this job stopped (a restart or a crash) "
                "before it finished; submit it again",
                f"/v1/jobs/{job.id}",
            )
        return job


class JobManager:
    """Creates jobs, runs them in the pool, and keeps their state in memory and, when
    given one, in the store."""

    def __init__(self, pool: WorkPool, history: int, store: Store | None = None) -> None:
        self.pool = pool
        self.history = history
        self.store = store
        self._jobs: OrderedDict[str, Job] = OrderedDict()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._beat: threading.Thread | None = None
        if store is not None:
            self._beat = threading.Thread(target=self._heartbeat, name="cleave-jobs", daemon=True)
            self._beat.start()

    def submit(
        self,
        kind: str,
        fn: Callable[[Progress], dict[str, Any]],
        on_done: Callable[[Job], None] | None = None,
    ) -> Job:
        """Queue ``fn(progress)``; its returned dict becomes the job's ``result``."""
        job = Job(id="job_" + secrets.token_hex(12), kind=kind)
        written = [0.0]

        def progress(fraction: float) -> None:
            job.progress = max(job.progress, min(1.0, max(0.0, float(fraction))))
            now = time.monotonic()
            if now - written[0] >= PROGRESS_WRITE_SECONDS:
                written[0] = now
                self._save(job, durable=False)

        def run() -> None:
            job.status = "running"
            job.stage = "running"
            job.started = time.time()
            self._save(job, durable=False)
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
                self._save(job, durable=True)
                if on_done is not None:
                    on_done(job)

        with self._lock:
            self._jobs[job.id] = job
            self._trim()
        self._save(job, durable=False)
        try:
            self.pool.submit(run)
        except BaseException:
            with self._lock:
                self._jobs.pop(job.id, None)
            raise
        return job

    def get(self, job_id: str) -> Job:
        """The job ``job_id``: this process's, else the store's (another replica's, or
        one from before a restart); :class:`NotFoundError` if unknown (or forgotten)."""
        with self._lock:
            job = self._jobs.get(job_id)
        if job is not None:
            return job
        state = None
        if self.store is not None:
            state = self.store.get_job(check_job_id(job_id))
        if state is None:
            raise NotFoundError(f"no job {job_id}")
        try:
            return Job.from_state(state)
        except (KeyError, TypeError, ValueError) as exc:
            raise NotFoundError(f"job {job_id} has an unreadable state") from exc

    def shutdown(self) -> None:
        """Stop refreshing the heartbeats."""
        self._stop.set()
        if self._beat is not None:
            self._beat.join(timeout=5)

    def _save(self, job: Job, durable: bool) -> None:
        if self.store is None:
            return
        state = {**job.to_json(), "progress": job.progress, "heartbeat": time.time()}
        try:
            self.store.put_job(job.id, state, durable=durable)
        except Exception as exc:  # the job goes on; this replica still answers for it
            log.warning("cannot store the state of job %s: %s", job.id, exc)

    def _heartbeat(self) -> None:
        while not self._stop.wait(HEARTBEAT_SECONDS):
            with self._lock:
                alive = [j for j in self._jobs.values() if j.finished is None]
            for job in alive:
                self._save(job, durable=False)

    def _trim(self) -> None:
        finished = [j.id for j in self._jobs.values() if j.finished is not None]
        for job_id in finished[: max(0, len(finished) - self.history)]:
            del self._jobs[job_id]
