"""The service's one settings object, filled from flags or ``CLEAVE_*`` variables."""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from cleave.env import parse_setting, variable


@dataclass(frozen=True)
class Settings:
    """Everything the service can be configured with.

    Each field can be set from the environment as ``CLEAVE_<FIELD>`` (upper case), e.g.
    ``CLEAVE_PORT=9000`` or ``CLEAVE_API_KEY=secret``; ``cleave serve`` flags override
    the environment. Values are parsed by :func:`cleave.env.parse_setting`, the parser
    the engine and the S3 store read their variables with; a bad one is refused with a
    :class:`~cleave.errors.SettingError` (a ``ValueError``) naming the variable.
    """

    host: str = "127.0.0.1"
    port: int = 8000
    #: Directory of the local store, or ``s3://bucket/optional/prefix`` for a bucket
    #: shared by every replica (docs/store-s3.md).
    store: str = "var/store"
    #: S3 store: ``http(s)://host:port`` of an S3-compatible server (MinIO); unset: AWS.
    #: Credentials come from boto3's chain (``AWS_ACCESS_KEY_ID``, ``AWS_SECRET_ACCESS_KEY``).
    s3_endpoint: str | None = None
    #: S3 store: the bucket's region (unset: ``us-east-1``).
    s3_region: str | None = None
    #: S3 store: create the bucket when it does not exist.
    s3_create_bucket: bool = False
    #: When set, every write (POST, PUT, DELETE) needs ``Authorization: Bearer <key>``
    #: or ``X-API-Key: <key>``.
    api_key: str | None = None
    #: Largest accepted request body (mesh and pattern uploads, JSON), counted on the
    #: bytes received, so a chunked upload without ``Content-Length`` is limited too.
    max_body_bytes: int = 64 * 1024 * 1024
    #: Largest mesh accepted for preparation, in triangles.
    max_triangles: int = 1_000_000
    #: Largest pattern the service generates on request, in cells.
    max_pattern_cells: int = 5_000
    #: Worker threads for CPU-heavy work (0: one per core).
    workers: int = 0
    #: Threads one fracture splits its largest passes over (0: one per core, at most 8;
    #: 1: none). Under a CPU limit, at most the limit.
    engine_threads: int = field(default=0, metadata={"minimum": 0})
    #: CPU-heavy requests allowed to wait for a worker; beyond it the answer is 503.
    queue_size: int = 16
    #: Seconds a client is told to wait (``Retry-After``) when the service is overloaded.
    retry_after: int = 2
    #: Keep this many finished jobs for ``GET /v1/jobs/{id}``.
    job_history: int = 1000
    #: Stored results (with their fragments) not read for this many days are removed by
    #: the retention sweep (0: kept); patterns, meshes and variant sets are always kept.
    retention_days: int = field(default=0, metadata={"minimum": 0})
    #: The stored results' total bytes the sweep keeps, the least recently read removed
    #: first (0: no limit).
    retention_bytes: int = field(default=0, metadata={"minimum": 0})
    #: Warm the engine (compile kernels, load patterns) before accepting requests.
    warm: bool = True
    #: Seed the store with the built-in patterns and the sample mesh at start-up.
    seed: bool = True

    @property
    def worker_count(self) -> int:
        """Worker threads actually used."""
        return self.workers if self.workers > 0 else max(1, os.cpu_count() or 1)

    @property
    def store_path(self) -> Path:
        """The local store directory."""
        return Path(self.store.removeprefix("file://"))

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None, **overrides: Any) -> Settings:
        """Defaults, then ``CLEAVE_*`` variables, then ``overrides`` (``None`` ignored)."""
        env = os.environ if environ is None else environ
        values: dict[str, Any] = {}
        for f in fields(cls):
            raw = env.get(variable(f.name))
            if raw is not None:
                values[f.name] = parse_setting(
                    f.name, str(f.type), raw, minimum=f.metadata.get("minimum")
                )
        values.update({k: v for k, v in overrides.items() if v is not None})
        return replace(cls(), **values)
