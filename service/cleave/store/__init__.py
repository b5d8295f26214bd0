"""Immutable, content-addressed artifact storage behind one small interface.

Routes and jobs talk to :class:`Store` only; :class:`LocalStore` (a directory) is the
embedded default, :class:`~cleave.store.s3.S3Store` (an S3-compatible bucket, shared by
every replica) the other backend. :func:`open_store` picks one from the store URL.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from cleave.store.base import KINDS, Artifact, Kind, Store, check_id, is_valid_id
from cleave.store.local import LocalStore

if TYPE_CHECKING:
    from cleave.store.s3 import S3Settings


def open_store(url: str, settings: S3Settings | None = None) -> Store:
    """The store at ``url``: ``s3://bucket/optional/prefix`` for an S3-compatible bucket
    (endpoint, region and bucket creation from ``settings``' ``s3_*`` fields, else from
    the ``CLEAVE_S3_*`` variables), otherwise a directory path or ``file://`` URL."""
    if url.startswith("s3://"):
        from cleave.store.s3 import open_s3  # boto3 is imported only when it is used

        return open_s3(url, settings)
    return LocalStore(url.removeprefix("file://"))


__all__ = [
    "KINDS",
    "Artifact",
    "Kind",
    "LocalStore",
    "Store",
    "check_id",
    "is_valid_id",
    "open_store",
]
