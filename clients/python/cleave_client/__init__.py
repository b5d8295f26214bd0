"""Python client for the Cleave HTTP service (httpx; sync and async; its own distribution,
``cleave-client``, whose only dependency is httpx).

::

    from cleave_client import Client

    with Client("http://127.0.0.1:8000") as cleave:
        mesh = cleave.upload_mesh("bunny.obj", progress=print)
        with cleave.fracture(mesh["id"], "uniform-200", impact=(0, 0.1, 0)) as stream:
            for fragment in stream:          # as each frame arrives
                print(fragment.id, fragment.volume, len(fragment.glb))
        glb = cleave.download_result(stream.result_id)

Methods return the service's JSON objects typed as the TypedDicts of
:mod:`cleave_client.types` (generated from ``openapi/openapi.json``). Errors are
:class:`APIError` subclasses carrying the problem details (``status``, ``type``,
``title``, ``detail``, ``problem``).
"""

from cleave_client._async import AsyncClient, AsyncFractureStream
from cleave_client._errors import (
    APIError,
    AuthError,
    BadRequestError,
    CleaveClientError,
    JobFailedError,
    JobTimeoutError,
    NotFoundError,
    OverloadedError,
    StreamError,
    TooLargeError,
)
from cleave_client._frames import Frame, FrameDecoder
from cleave_client._models import ConvexShape, Fragment
from cleave_client._sync import Client, FractureStream

__all__ = [
    "APIError",
    "AsyncClient",
    "AsyncFractureStream",
    "AuthError",
    "BadRequestError",
    "CleaveClientError",
    "Client",
    "ConvexShape",
    "FractureStream",
    "Fragment",
    "Frame",
    "FrameDecoder",
    "JobFailedError",
    "JobTimeoutError",
    "NotFoundError",
    "OverloadedError",
    "StreamError",
    "TooLargeError",
]
