"""``/v1/jobs``: status and progress of background jobs (mesh preparation)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from cleave.api.deps import CoreDep, JobId
from cleave.api.schemas import JobInfo

router = APIRouter(prefix="/v1/jobs", tags=["jobs"])


@router.get(
    "/{job_id}",
    operation_id="getJob",
    summary="A job's status and progress (0…1); on success its result names the mesh",
    response_model=JobInfo,
    responses={404: {"description": "unknown job"}},
)
async def get_job(job_id: JobId, core: CoreDep) -> dict[str, Any]:
    return core.jobs.get(job_id).to_json()
