"""The S3-compatible store backend: every replica pointed at one bucket sees one store.

The store URL is ``s3://<bucket>/<optional/prefix>``. The endpoint (for MinIO or another
S3-compatible server), the region and whether to create a missing bucket come from
:class:`S3Options` (the ``s3_*`` settings, ``CLEAVE_S3_ENDPOINT``, ``CLEAVE_S3_REGION``,
``CLEAVE_S3_CREATE_BUCKET``); credentials come from boto3's usual chain
(``AWS_ACCESS_KEY_ID`` / ``AWS_SECRET_ACCESS_KEY``, ``~/.aws``, instance roles). Path-style
addressing is used, which MinIO and every S3-compatible server accept.

Layout under the prefix::

    records/<kind>/<id>.json          the artifact's record: id, kind, size, sha256, meta
    blobs/<kind>/<id>/<sha256>        its bytes, named by their own hash
    reads/<kind>/<id>                 empty; its LastModified is the artifact's last read

A put writes the blob first, then the record with ``If-None-Match: *``; an artifact exists
exactly when its record does, and a single S3 PUT is atomic, so a reader sees the whole
artifact or none of it. The conditional write makes the first writer win when two
replicas put the same ID at once: the loser gets ``412``, reads the winner's record and
returns it, as a put of an existing ID does. Because the blob's key holds its own hash,
the loser's blob can never replace the bytes the winner's record describes (it is an
orphan, removed by :meth:`S3Store.delete`). A crash between the two writes leaves only
such an orphan blob. ``durable`` is accepted and ignored: an acknowledged S3 PUT is
durable.

A read is recorded (:meth:`S3Store.mark_read`) by rewriting the artifact's empty
``reads/`` marker on a background thread, at most once a minute per artifact and replica;
one listing of ``reads/<kind>/`` gives every artifact's last read (:meth:`S3Store.read_times`),
as every replica recorded it.

Records are immutable, so each replica caches those it has read, for ``record_ttl``
seconds (10 by default): ``info``, asked on every request, costs no round trip on a hit.
Listings always ask the bucket (paginated), and a ``get`` always reads it, so both see at
once an artifact that another replica deleted; ``info`` and ``exists`` see the deletion
when the cached record expires. A delete racing a new put of the same ID on another
replica can leave that ID unreadable (``get``: not found) until it is deleted again.

Failures are :class:`~cleave.errors.StoreError` subclasses with a one-line message:
:class:`S3UnreachableError` (no answer from the endpoint) and :class:`S3AccessError`
(missing or refused credentials); no botocore exception leaves this module.
"""

from __future__ import annotations

import contextlib
import json
import logging
import threading
import time
from collections.abc import Iterator, Mapping
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from hashlib import sha256
from typing import TYPE_CHECKING, Any, Protocol, cast
from urllib.parse import urlsplit

# boto3 and botocore ship no type information (their stubs are not installed); the client
# itself is typed by mypy-boto3-s3.
import boto3  # type: ignore[import-untyped]
from botocore.config import Config  # type: ignore[import-untyped]
from botocore.exceptions import (  # type: ignore[import-untyped]
    BotoCoreError,
    ClientError,
    NoCredentialsError,
    PartialCredentialsError,
)
from botocore.exceptions import ConnectionError as BotoConnectionError

from cleave.env import env_setting
from cleave.errors import NotFoundError, StoreError
from cleave.store.base import (
    KINDS,
    LISTED,
    Artifact,
    Kind,
    Store,
    check_id,
    check_job_id,
    is_valid_id,
)
from cleave_geometry.canonical import canonical_json

#: Records cached per kind that is not LISTED (results, fragments, sources).
CACHED_RECORDS = 2048
#: A replica rewrites an artifact's read marker at most once per this many seconds.
READ_GRANULARITY = 60.0
#: Artifacts whose last marker write a replica remembers (for that throttle).
REMEMBERED_READS = 8192

log = logging.getLogger("cleave.store")

if TYPE_CHECKING:
    from mypy_boto3_s3 import S3Client
    from mypy_boto3_s3.literals import BucketLocationConstraintType

DEFAULT_REGION = "us-east-1"
_ACCESS_CODES = frozenset(
    {
        "AccessDenied",
        "InvalidAccessKeyId",
        "SignatureDoesNotMatch",
        "InvalidToken",
        "ExpiredToken",
        "AllAccessDisabled",
        "403",
    }
)
_MISSING_CODES = frozenset({"NoSuchKey", "404", "NotFound"})


class S3UnreachableError(StoreError):
    """The S3 endpoint did not answer (refused, timed out, unknown host)."""


class S3AccessError(StoreError):
    """The S3 credentials are missing, wrong or not allowed to use the bucket."""


class S3Settings(Protocol):
    """What :func:`cleave.store.open_store` reads from the service settings."""

    @property
    def s3_endpoint(self) -> str | None: ...
    @property
    def s3_region(self) -> str | None: ...
    @property
    def s3_create_bucket(self) -> bool: ...


@dataclass(frozen=True)
class S3Options:
    """Where the bucket is served and how to open it."""

    #: ``http(s)://host:port`` of an S3-compatible server; ``None``: AWS S3 itself.
    endpoint: str | None = None
    region: str | None = None
    #: Create the bucket when it does not exist (else opening fails).
    create_bucket: bool = False

    @classmethod
    def from_settings(cls, settings: S3Settings) -> S3Options:
        """The options held by the service settings."""
        return cls(settings.s3_endpoint, settings.s3_region, settings.s3_create_bucket)

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None) -> S3Options:
        """``CLEAVE_S3_ENDPOINT``, ``CLEAVE_S3_REGION``, ``CLEAVE_S3_CREATE_BUCKET``, read
        as the service settings read them (:mod:`cleave.env`: a bad boolean is a
        :class:`~cleave.errors.SettingError`)."""
        return cls(
            env_setting("s3_endpoint", "str | None", environ),
            env_setting("s3_region", "str | None", environ),
            bool(env_setting("s3_create_bucket", "bool", environ)),
        )


def parse_url(url: str) -> tuple[str, str]:
    """``(bucket, prefix)`` of ``s3://bucket/some/prefix`` (prefix without slashes at
    either end; ``""`` for the bucket's root)."""
    parts = urlsplit(url)
    if parts.scheme != "s3" or not parts.netloc or parts.query or parts.fragment:
        raise StoreError(f"not an S3 store URL (s3://bucket/optional/prefix): {url!r}")
    return parts.netloc, parts.path.strip("/")


class S3Store(Store):
    """Artifacts as objects in an S3 bucket (see the module docstring for the layout)."""

    def __init__(
        self,
        bucket: str,
        prefix: str = "",
        options: S3Options | None = None,
        *,
        access_key: str | None = None,
        secret_key: str | None = None,
        record_ttl: float = 10.0,
        page_size: int = 1000,
    ) -> None:
        self.options = options or S3Options()
        self.bucket = bucket
        self.prefix = f"{prefix.strip('/')}/" if prefix.strip("/") else ""
        self._where = self.options.endpoint or "AWS S3"
        self._lock = threading.Lock()
        self.record_ttl = record_ttl
        self.page_size = page_size
        #: Records read or written, each with the monotonic time it was last confirmed.
        self._cache: dict[Kind, dict[str, tuple[Artifact, float]]] = {k: {} for k in KINDS}
        #: (kind, id) -> the read time of the marker this replica last wrote, oldest first
        self._marked: dict[tuple[Kind, str], float] = {}
        self._marker: ThreadPoolExecutor | None = None
        config = Config(
            s3={"addressing_style": "path"},
            connect_timeout=5,
            read_timeout=60,
            retries={"mode": "standard", "max_attempts": 3},
        )
        with self._errors(f"open bucket {bucket}"):
            session = boto3.session.Session(
                aws_access_key_id=access_key,
                aws_secret_access_key=secret_key,
                region_name=self.options.region or DEFAULT_REGION,
            )
            self._s3: S3Client = session.client(
                "s3", endpoint_url=self.options.endpoint, config=config
            )
        self._open_bucket()

    @classmethod
    def from_url(cls, url: str, options: S3Options | None = None) -> S3Store:
        """The store at ``s3://bucket/prefix``."""
        bucket, prefix = parse_url(url)
        return cls(bucket, prefix, options)

    def __repr__(self) -> str:
        return f"S3Store(s3://{self.bucket}/{self.prefix} at {self._where})"

    # -- jobs ----------------------------------------------------------------------

    def put_job(self, id: str, state: dict[str, Any], *, durable: bool = True) -> None:
        key = f"{self.prefix}jobs/{check_job_id(id)}.json"
        with self._errors(f"store job {id}"):
            self._s3.put_object(
                Bucket=self.bucket,
                Key=key,
                Body=canonical_json(state),
                ContentType="application/json",
            )

    def get_job(self, id: str) -> dict[str, Any] | None:
        key = f"{self.prefix}jobs/{check_job_id(id)}.json"
        try:
            with self._errors(f"read job {id}", missing_ok=True):
                body = self._s3.get_object(Bucket=self.bucket, Key=key)["Body"]
                with body:
                    raw = body.read()
        except _MissingError:
            return None
        try:
            state = json.loads(raw)
        except ValueError:
            raise StoreError(f"the stored state of job {id} is unreadable") from None
        return state if isinstance(state, dict) else None

    # -- keys ----------------------------------------------------------------------

    def _record_key(self, kind: Kind, id: str) -> str:
        check_id(kind, id)
        return f"{self.prefix}records/{kind}/{id}.json"

    def _blob_dir(self, kind: Kind, id: str) -> str:
        check_id(kind, id)
        return f"{self.prefix}blobs/{kind}/{id}/"

    def _read_key(self, kind: Kind, id: str) -> str:
        check_id(kind, id)
        return f"{self.prefix}reads/{kind}/{id}"

    # -- reads ---------------------------------------------------------------------

    def mark_read(self, kind: Kind, id: str, when: float | None = None) -> None:
        """Rewrite the artifact's read marker on a background thread, unless this replica
        did within :data:`READ_GRANULARITY` seconds (the marker's time is the bucket's
        clock; ``when`` only throttles)."""
        key = self._read_key(kind, id)
        when = time.time() if when is None else when
        with self._lock:
            if when - self._marked.get((kind, id), -READ_GRANULARITY) < READ_GRANULARITY:
                return
            self._marked.pop((kind, id), None)
            self._marked[(kind, id)] = when
            if len(self._marked) > REMEMBERED_READS:
                del self._marked[next(iter(self._marked))]
            if self._marker is None:
                self._marker = ThreadPoolExecutor(1, thread_name_prefix="cleave-s3-reads")
            self._marker.submit(self._write_marker, key)

    def _write_marker(self, key: str) -> None:
        try:
            with self._errors("record a read"):
                self._s3.put_object(Bucket=self.bucket, Key=key, Body=b"")
        except StoreError as exc:  # the read is not recorded: the artifact looks older
            log.warning("%s", exc)

    def read_times(self, kind: Kind) -> dict[str, float]:
        """Every read marker's LastModified under ``reads/<kind>/`` (one listing)."""
        if kind not in KINDS:
            raise NotFoundError(f"unknown artifact kind {kind!r}")
        base = f"{self.prefix}reads/{kind}/"
        out: dict[str, float] = {}
        for key, modified in self._stamped_keys(base):
            name = key[len(base) :]
            if is_valid_id(name):
                out[name] = modified
        return out

    # -- interface -----------------------------------------------------------------

    def put(
        self, kind: Kind, id: str, data: bytes, meta: dict[str, Any], *, durable: bool = True
    ) -> Artifact:
        record_key = self._record_key(kind, id)
        with contextlib.suppress(NotFoundError):
            return self.info(kind, id)
        artifact = Artifact(kind, id, len(data), sha256(data).hexdigest(), dict(meta))
        record = canonical_json(_record(artifact), spaced=True)
        what = f"store {kind[:-1]} {id}"
        with self._errors(what):
            self._s3.put_object(
                Bucket=self.bucket, Key=self._blob_dir(kind, id) + artifact.sha256, Body=data
            )
        for _attempt in range(3):
            try:
                with self._errors(what, conflict_ok=True):
                    self._s3.put_object(
                        Bucket=self.bucket,
                        Key=record_key,
                        Body=record,
                        ContentType="application/json",
                        IfNoneMatch="*",
                    )
            except _ConflictError:
                # Another writer's record landed first: theirs is the stored artifact
                # (unless it was deleted meanwhile: then write ours again).
                with contextlib.suppress(NotFoundError):
                    return self.info(kind, id)
                continue
            self._remember(artifact)
            return artifact
        raise StoreError(f"cannot {what}: other writers kept replacing it")

    def get(self, kind: Kind, id: str) -> bytes:
        artifact = self.info(kind, id)
        try:
            with self._errors(f"read {kind[:-1]} {id}", missing_ok=True):
                body = self._s3.get_object(
                    Bucket=self.bucket, Key=self._blob_dir(kind, id) + artifact.sha256
                )["Body"]
                with body:
                    data: bytes = body.read()
                    return data
        except _MissingError:
            self._forget(kind, id)  # deleted by another replica
            raise NotFoundError(f"no {kind[:-1]} {id}") from None

    def info(self, kind: Kind, id: str) -> Artifact:
        check_id(kind, id)
        now = time.monotonic()
        with self._lock:
            hit = self._cache[kind].get(id)
        if hit is not None and now - hit[1] < self.record_ttl:
            return hit[0]
        artifact = self._fetch_record(kind, id)
        if artifact is None:
            self._forget(kind, id)
            raise NotFoundError(f"no {kind[:-1]} {id}")
        self._remember(artifact, now)
        return artifact

    def list(self, kind: Kind) -> list[Artifact]:
        if kind not in KINDS:
            raise NotFoundError(f"unknown artifact kind {kind!r}")
        now = time.monotonic()
        ids = sorted(self._list_ids(kind))
        found: dict[str, Artifact] = {}
        with self._lock:
            cached = self._cache[kind]
            for gone in set(cached) - set(ids):
                del cached[gone]
            for i in ids:  # listed just now: still there
                if i in cached:
                    found[i] = cached[i][0]
                    cached[i] = (found[i], now)
            missing = [i for i in ids if i not in found]
        if missing:
            with ThreadPoolExecutor(max_workers=min(8, len(missing))) as pool:
                for artifact in pool.map(lambda i: self._fetch_record(kind, i), missing):
                    if artifact is not None:  # None: deleted since the listing
                        found[artifact.id] = artifact
                        self._remember(artifact, now)
        return [found[i] for i in ids if i in found]

    def delete(self, kind: Kind, id: str) -> None:
        record_key = self._record_key(kind, id)
        self._forget(kind, id)
        if self._fetch_record(kind, id) is None:
            raise NotFoundError(f"no {kind[:-1]} {id}")
        what = f"delete {kind[:-1]} {id}"
        with self._errors(what):
            self._s3.delete_object(Bucket=self.bucket, Key=record_key)  # gone at once
            keys = [*self._keys(self._blob_dir(kind, id)), self._read_key(kind, id)]
            for start in range(0, len(keys), 1000):
                self._s3.delete_objects(
                    Bucket=self.bucket,
                    Delete={"Objects": [{"Key": k} for k in keys[start : start + 1000]]},
                )

    def rebuild_index(self) -> int:
        """Forget the cached records and list the bucket; returns the artifact count."""
        with self._lock:
            self._cache = {k: {} for k in KINDS}
        return super().rebuild_index()

    # -- internals -----------------------------------------------------------------

    def _remember(self, artifact: Artifact, now: float | None = None) -> None:
        with self._lock:
            cached = self._cache[artifact.kind]
            cached.pop(artifact.id, None)
            cached[artifact.id] = (artifact, time.monotonic() if now is None else now)
            if artifact.kind not in LISTED and len(cached) > CACHED_RECORDS:
                del cached[next(iter(cached))]  # the least recently remembered

    def _forget(self, kind: Kind, id: str) -> None:
        with self._lock:
            self._cache[kind].pop(id, None)

    def _open_bucket(self) -> None:
        try:
            with self._errors(f"open bucket {self.bucket}", missing_ok=True):
                self._s3.head_bucket(Bucket=self.bucket)
            return
        except _MissingError:
            if not self.options.create_bucket:
                raise StoreError(
                    f"S3 bucket {self.bucket!r} does not exist at {self._where} "
                    "(create it, or set CLEAVE_S3_CREATE_BUCKET=1)"
                ) from None
        region = self.options.region or DEFAULT_REGION
        try:
            with self._errors(f"create bucket {self.bucket}", conflict_ok=True):
                if region == DEFAULT_REGION:
                    self._s3.create_bucket(Bucket=self.bucket)
                else:
                    self._s3.create_bucket(
                        Bucket=self.bucket,
                        CreateBucketConfiguration={
                            "LocationConstraint": cast("BucketLocationConstraintType", region)
                        },
                    )
        except _ConflictError:
            pass  # created meanwhile (another replica, or ours already)

    def _fetch_record(self, kind: Kind, id: str) -> Artifact | None:
        """The record as stored in the bucket, or ``None`` when there is none."""
        try:
            with self._errors(f"read {kind[:-1]} {id}", missing_ok=True):
                body = self._s3.get_object(Bucket=self.bucket, Key=self._record_key(kind, id))[
                    "Body"
                ]
                with body:
                    raw = body.read()
        except _MissingError:
            return None
        try:
            entry = json.loads(raw)
            artifact = Artifact(
                kind, str(entry["id"]), int(entry["size"]), str(entry["sha256"]), entry["meta"]
            )
        except (ValueError, KeyError, TypeError):
            raise StoreError(f"the stored record of {kind[:-1]} {id} is unreadable") from None
        if entry.get("kind") != kind or artifact.id != id:
            raise StoreError(f"the stored record of {kind[:-1]} {id} names another artifact")
        return artifact

    def _list_ids(self, kind: Kind) -> Iterator[str]:
        base = f"{self.prefix}records/{kind}/"
        for key in self._keys(base):
            name = key[len(base) :]
            if name.endswith(".json") and is_valid_id(name[:-5]):
                yield name[:-5]

    def _keys(self, prefix: str) -> Iterator[str]:
        for key, _ in self._stamped_keys(prefix):
            yield key

    def _stamped_keys(self, prefix: str) -> Iterator[tuple[str, float]]:
        """The keys under ``prefix`` with their LastModified (a Unix time; 0 if absent)."""
        with self._errors(f"list {prefix or 'the bucket'}"):
            pages = self._s3.get_paginator("list_objects_v2").paginate(
                Bucket=self.bucket, Prefix=prefix, PaginationConfig={"PageSize": self.page_size}
            )
            for page in pages:
                for obj in page.get("Contents", []):
                    if "Key" in obj:
                        modified = obj.get("LastModified")
                        yield obj["Key"], modified.timestamp() if modified else 0.0

    @contextmanager
    def _errors(
        self, what: str, *, missing_ok: bool = False, conflict_ok: bool = False
    ) -> Iterator[None]:
        """Turn botocore's exceptions into Cleave's (or the private ``_MissingError`` and
        ``_ConflictError`` signals, when the caller handles those)."""
        try:
            yield
        except ClientError as exc:
            raise self._client_error(exc, what, missing_ok, conflict_ok) from None
        except (NoCredentialsError, PartialCredentialsError):
            raise S3AccessError(
                f"cannot {what}: no S3 credentials (set AWS_ACCESS_KEY_ID and "
                "AWS_SECRET_ACCESS_KEY)"
            ) from None
        except BotoConnectionError as exc:
            raise S3UnreachableError(
                f"cannot {what}: the S3 endpoint {self._where} is unreachable ({_reason(exc)})"
            ) from None
        except BotoCoreError as exc:
            raise StoreError(f"cannot {what} in s3://{self.bucket}: {exc}") from None

    def _client_error(
        self, exc: ClientError, what: str, missing_ok: bool, conflict_ok: bool
    ) -> Exception:
        """The exception (or private signal) a botocore ``ClientError`` becomes."""
        error = exc.response.get("Error", {})
        code = str(error.get("Code", ""))
        status = exc.response.get("ResponseMetadata", {}).get("HTTPStatusCode", 0)
        if missing_ok and (code in _MISSING_CODES or code == "NoSuchBucket" or status == 404):
            return _MissingError()
        if conflict_ok and (
            status in (409, 412) or code in ("BucketAlreadyOwnedByYou", "PreconditionFailed")
        ):
            return _ConflictError()
        if code in _ACCESS_CODES or status == 403:
            return S3AccessError(
                f"cannot {what}: access to s3://{self.bucket} at {self._where} was "
                f"refused ({code or status}); check AWS_ACCESS_KEY_ID / "
                "AWS_SECRET_ACCESS_KEY"
            )
        if code == "NoSuchBucket":
            return StoreError(
                f"cannot {what}: S3 bucket {self.bucket!r} does not exist at {self._where}"
            )
        message = error.get("Message") or code or f"HTTP {status}"
        return StoreError(f"cannot {what} in s3://{self.bucket}: {message}")


class _MissingError(Exception):
    """The key or bucket does not exist (handled by the caller)."""


class _ConflictError(Exception):
    """A conditional write lost, or the bucket exists already (handled by the caller)."""


def _reason(exc: Exception) -> str:
    """``[Errno 111] Connection refused`` rather than botocore's message (a URL)."""
    cause = getattr(exc, "kwargs", {}).get("error")
    if cause is not None:
        return str(cause).rsplit(": ", 1)[-1]
    return str(exc).split(": ", 1)[0]


def _record(a: Artifact) -> dict[str, Any]:
    return {"kind": a.kind, "id": a.id, "size": a.size, "sha256": a.sha256, "meta": a.meta}


def open_s3(url: str, settings: S3Settings | None = None) -> S3Store:
    """The store at an ``s3://`` URL, with options from ``settings`` or the environment."""
    options = S3Options.from_env() if settings is None else S3Options.from_settings(settings)
    return S3Store.from_url(url, options)


__all__: list[str] = [
    "S3AccessError",
    "S3Options",
    "S3Settings",
    "S3Store",
    "S3UnreachableError",
    "open_s3",
    "parse_url",
]
