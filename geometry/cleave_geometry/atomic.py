"""The one atomic file write: readers see the old file or the whole new one, never a part."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path


def write_atomic(
    path: str | os.PathLike[str],
    data: bytes,
    *,
    mode: int | None = None,
    durable: bool = True,
    tmp_prefix: str | None = None,
    flush_folder: bool | None = None,
) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename.

    ``durable`` (the default): the file is flushed to disk (``fsync``) before the rename
    and its folder after it, so the new contents survive a crash once this returns.
    ``mode``: the file's permission bits (default: ``0o666`` less the umask, as
    :func:`open` would create it). ``tmp_prefix`` names the temporary file (default:
    ``.<name>.``, ending ``.tmp``). ``flush_folder`` (default: ``durable``) flushes the
    folder after the rename. On any failure the temporary file is removed and ``path``
    is left as it was. Returns ``path``.
    """
    target = Path(path)
    folder = target.parent
    prefix = f".{target.name}." if tmp_prefix is None else tmp_prefix
    suffix = ".tmp" if tmp_prefix is None else ""
    tmp = write_temp(folder, data, flush=durable, prefix=prefix, suffix=suffix)
    try:
        os.chmod(tmp, _default_mode() if mode is None else mode)  # mkstemp creates 0600
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    if durable if flush_folder is None else flush_folder:
        fsync_dir(folder, strict=False)
    return target


def write_temp(
    folder: str | os.PathLike[str], data: bytes, *, flush: bool, prefix: str, suffix: str = ""
) -> str:
    """A new temporary file (mode 0600) in ``folder`` holding ``data``, flushed to disk
    (``fsync``) when ``flush``; its path. Removed again if writing fails."""
    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=folder)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            if flush:
                os.fsync(fh.fileno())
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return tmp


def _default_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def fsync_dir(folder: str | os.PathLike[str], *, strict: bool = True) -> None:
    """Flush ``folder``'s entries (the renames into it) to disk. ``strict=False``: a
    no-op where folders cannot be opened or flushed, instead of an ``OSError``."""
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        if strict:
            raise
        return
    try:
        os.fsync(fd)
    except OSError:
        if strict:
            raise
    finally:
        os.close(fd)


__all__ = ["fsync_dir", "write_atomic", "write_temp"]
