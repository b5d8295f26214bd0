"""Keeping freed memory in the process, so large temporaries are reused (service, CLI, bench).

A fracture allocates and frees many arrays of a few megabytes. glibc serves each of them
with a fresh ``mmap`` (above its mmap threshold) and returns it to the system when freed,
so every request pays the page faults of mapping and zeroing them again: about a fifth
of a 200-cell fracture of the bunny. With a fixed 32 MiB threshold and a high trim
threshold, freed blocks stay in the heap and the next request reuses them (the peak
resident size barely changes). Elsewhere than glibc this does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
_done: bool | None = None


def keep_freed_memory() -> bool:
    """Tune glibc's allocator as above (once per process); whether it applied."""
    global _done
    if _done is not None:
        return _done
    _done = False
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    _done = bool(mallopt(_M_MMAP_THRESHOLD, 32 << 20)) and bool(
        mallopt(_M_TRIM_THRESHOLD, 512 << 20)
    )
    return _done
