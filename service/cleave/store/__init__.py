"""Immutable, content-addressed artifact storage behind one small interface.

Routes and jobs talk to :class:`Store` only; :class:`LocalStore` (a directory) is the
embedded default. Another backend (an S3-compatible object store) implements the same
five methods and is chosen in :func:`open_store` without touching the routes.
"""

from cleave.store.base import KINDS, Artifact, Kind, Store, check_id, is_valid_id
from cleave.store.local import LocalStore


def open_store(url: str) -> Store:
    """The store at ``url``: a directory path (or ``file://`` URL) for now."""
    path = url.removeprefix("file://")
    return LocalStore(path)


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
