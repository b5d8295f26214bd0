"""``/v1/meshes``: upload (preparation runs as a job), list, get, download, delete."""

from __future__ import annotations

from functools import partial
from typing import Any

from fastapi import APIRouter, Query, Request, Response
from starlette.datastructures import UploadFile
from starlette.requests import Request as StarletteRequest
from starlette.responses import JSONResponse

from cleave.api.deps import CoreDep, MeshId, WriteAccess
from cleave.api.errors import ProblemError, UnsupportedMediaTypeError
from cleave.api.http import immutable_json, immutable_loaded, media_type, read_body
from cleave.api.schemas import JobInfo, MeshInfo, MeshList

router = APIRouter(prefix="/v1/meshes", tags=["meshes"])

#: Raw upload media types and the mesh format each selects.
MESH_MEDIA: dict[str, str | None] = {
    "model/obj": "obj",
    "model/stl": "stl",
    "application/sla": "stl",
    "model/ply": "ply",
    "application/ply": "ply",
    "model/gltf-binary": "glb",
    "model/gltf+json": "gltf",
    "application/zip": "zip",  # one mesh file and its MTL, textures, glTF buffers
    "application/octet-stream": None,  # the format is sniffed (or given as ?format=)
}
MULTIPART = "multipart/form-data"
ARTIFACT_MEDIA = "application/vnd.cleave.prepared-mesh"

_binary = {"schema": {"type": "string", "format": "binary"}}
UPLOAD_BODY: dict[str, Any] = {
    "requestBody": {
        "required": True,
        "description": "the mesh file as the raw body (its media type), or multipart/form-data "
        "with the file in the field `file`. Textures: a GLB embeds its images; an OBJ with "
        "its MTL and images (or a glTF with its buffers and images) comes as a .zip "
        "(`application/zip`) holding exactly one mesh file, the other files named relative "
        "to it",
        "content": {
            **dict.fromkeys(MESH_MEDIA, _binary),
            MULTIPART: {
                "schema": {
                    "type": "object",
                    "properties": {"file": {"type": "string", "format": "binary"}},
                    "required": ["file"],
                }
            },
        },
    }
}


def _mesh_json(meta: dict[str, Any]) -> dict[str, Any]:
    return {"status": "ready", **meta}


async def _upload_parts(request: Request, limit: int) -> tuple[bytes, str | None, str | None]:
    """``(data, filename, format)`` from a raw or multipart upload (bounded)."""
    kind = media_type(request)
    if kind != MULTIPART and kind not in MESH_MEDIA:
        raise UnsupportedMediaTypeError(kind, [*MESH_MEDIA, MULTIPART])
    body = await read_body(request, limit)
    if kind != MULTIPART:
        return body, None, MESH_MEDIA[kind]

    async def replay() -> dict[str, Any]:
        return {"type": "http.request", "body": body, "more_body": False}

    try:
        form = await StarletteRequest(request.scope, replay).form()
    except Exception as exc:  # a malformed multipart body
        raise ProblemError(400, f"malformed multipart body: {exc}") from None
    try:
        upload = form.get("file")
        if not isinstance(upload, UploadFile):
            raise ProblemError(422, "multipart upload needs the mesh file in the field 'file'")
        data = await upload.read()
        sub = (upload.content_type or "").split(";")[0].strip().lower()
        return data, upload.filename, MESH_MEDIA.get(sub)
    finally:
        await form.close()  # the parts' spooled temporary files


@router.post(
    "",
    operation_id="uploadMesh",
    summary="Upload a mesh; its preparation runs as a job",
    status_code=202,
    response_model=JobInfo,
    responses={
        202: {
            "description": "preparation started; `Location` is the job",
            "headers": {"Location": {"schema": {"type": "string"}}},
        },
        401: {"description": "API key required"},
        413: {"description": "body or triangle count over the limits"},
        415: {"description": "not a mesh media type"},
        503: {"description": "overloaded"},
    },
    openapi_extra=UPLOAD_BODY,
)
async def upload_mesh(
    request: Request,
    core: CoreDep,
    _auth: WriteAccess,
    name: str | None = Query(
        None, max_length=100, pattern=r"^[A-Za-z0-9._-]+$", description="a label"
    ),
    format: str | None = Query(
        None,
        pattern="^(obj|stl|ply|glb|gltf|zip)$",
        description="the file format, if not implied",
    ),
    max_hull_vertices: int | None = Query(
        None, ge=4, le=255, description="vertex budget per collision hull (default 64)"
    ),
) -> Response:
    data, filename, fmt = await _upload_parts(request, core.settings.max_body_bytes)
    job = core.meshes.start_prepare(
        data,
        filename=filename,
        fmt=format or fmt,
        name=name,
        max_hull_vertices=max_hull_vertices,
    )
    return JSONResponse(job.to_json(), status_code=202, headers={"Location": f"/v1/jobs/{job.id}"})


@router.get(
    "", operation_id="listMeshes", summary="List the prepared meshes", response_model=MeshList
)
async def list_meshes(core: CoreDep) -> dict[str, Any]:
    return {"meshes": [_mesh_json(a.meta) for a in core.meshes.stored()]}


@router.get(
    "/{mesh_id}",
    operation_id="getMesh",
    summary="A prepared mesh: diagnosis, repairs, decomposition, status",
    response_model=MeshInfo,
    responses={304: {"description": "not modified"}, 404: {"description": "unknown mesh"}},
)
async def get_mesh(mesh_id: MeshId, request: Request, core: CoreDep) -> Response:
    art = core.meshes.info(core.meshes.resolve(mesh_id))
    return immutable_json(request, f"{art.id}.json", _mesh_json(art.meta))


@router.get(
    "/{mesh_id}/file",
    operation_id="downloadMesh",
    summary="Download the prepared-mesh artifact",
    response_class=Response,
    responses={
        200: {"content": {ARTIFACT_MEDIA: _binary}},
        304: {"description": "not modified"},
        404: {"description": "unknown mesh"},
    },
)
async def download_mesh(mesh_id: MeshId, request: Request, core: CoreDep) -> Response:
    mid = core.meshes.resolve(mesh_id)
    return await immutable_loaded(
        request, f"{mid}.bin", partial(core.meshes.file, mid), ARTIFACT_MEDIA
    )


@router.delete(
    "/{mesh_id}",
    operation_id="deleteMesh",
    summary="Delete a prepared mesh",
    status_code=204,
    response_class=Response,
    responses={401: {"description": "API key required"}, 404: {"description": "unknown mesh"}},
)
async def delete_mesh(mesh_id: MeshId, core: CoreDep, _auth: WriteAccess) -> Response:
    core.meshes.delete(core.meshes.resolve(mesh_id))
    return Response(status_code=204)
